"""Studies that compare schemes over many signals: :mod:`~repswitch.studies.breathing`, the real-breathing study."""
