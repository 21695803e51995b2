"""``--design FILE``: ``simulate``, ``certify``, ``lmi-map`` and ``replay`` on the design of a TOML file.

Without the option every command runs on the paper's endoscope axis, as its own options say.  With
it, the design of the file (:func:`repswitch.io.designfile.load_design`) replaces them: an option
that the file sets (the plant's ``Ts``, ``N``, ``Q``, ``C``, ``Cref``, the law, its noise level) is
refused, whether the file gives that value or leaves it to its default, so that a result is never
computed for a mixture of the two.  The file is read and checked before anything is computed or
written.
"""
from __future__ import annotations

from ..design import ControllerDesign
from ..io.designfile import DesignFile, design_record, load_design

__all__ = ["add_design_option", "design_file", "record"]


def add_design_option(parser) -> None:
    """Add ``--design FILE`` to the sub-command's parser."""
    parser.add_argument("--design", default=None, metavar="FILE",
                        help="TOML design file: plant (b, a, d, Ts), N or period, Q, C, Cref, switch law and noise "
                             "(schema: repswitch.io.designfile; the options it sets, such as --N, are then refused); "
                             "default: the paper's endoscope axis")


def design_file(args, fixed: dict) -> DesignFile | None:
    """The file of ``--design``, read and checked; ``None`` without the option.

    ``fixed`` maps each option the file replaces (``"--N"``) to its attribute of ``args`` (``"N"``),
    whose default must be ``None``: an option given with ``--design`` is refused (``ValueError``).
    """
    if args.design is None:
        return None
    given = [option for option, dest in fixed.items() if getattr(args, dest) is not None]
    if given:
        raise ValueError(f"{', '.join(given)} cannot be combined with --design {args.design}: the design file holds "
                         f"the design (a value it leaves out is the file's default, not the option's); change the "
                         f"file or leave out {', '.join(given)}")
    return load_design(args.design)


def record(design: ControllerDesign, source: DesignFile | None) -> dict:
    """The ``"design"`` entry of a command's JSON: the file's record (:meth:`DesignFile.record
    <repswitch.io.designfile.DesignFile.record>`, ``design`` being the file's), else
    :func:`~repswitch.io.designfile.design_record` of ``design``."""
    return source.record() if source is not None else design_record(design)
