"""Studies that compare schemes over many signals: :mod:`.breathing`, the real-breathing study."""
