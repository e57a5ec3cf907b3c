"""What the commands of ``viseme-solve`` share: the usage error, number parsing, the output formats
and the options both the single solve and ``batch`` take (frame rate, constraint, viseme set,
timing, format, the exporters' options, ``--version``)."""

from __future__ import annotations

import argparse
import importlib.metadata
import math
import os
from typing import Iterable

PROG = "viseme-solve"
DISTRIBUTION = "viseme-editor"
MAX_FPS = 1000.0
BASE_FORMATS = ("json", "csv")
BASE_EXTENSIONS = {"json": ".json", "csv": ".csv"}
# Outputs that are a folder of images rather than one text file (the single solve only).
IMAGE_FORMATS = ("png",)


class UsageError(Exception):
    """Bad usage of a command (exit status 2); the message is one line naming the option."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are a UsageError (one line), not the usage block and an exit."""

    def error(self, message: str) -> None:
        raise UsageError(message)


def package_version() -> str:
    """The installed distribution's version; the source tree's when it is not installed."""
    try:
        return importlib.metadata.version(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        import viseme_editor

        return viseme_editor.__version__


def add_version(parser: argparse.ArgumentParser, prog: str) -> None:
    parser.add_argument("--version", action="version", version=f"{prog} {package_version()}")


def formats() -> tuple[str, ...]:
    """json, csv, then every exporter of viseme_editor.io.export."""
    from viseme_editor.io.export import EXPORTERS

    return BASE_FORMATS + tuple(name for name in EXPORTERS if name not in BASE_FORMATS)


def format_extension(fmt: str) -> str:
    """The file extension of an output in format `fmt` (".json", ".dat", ...)."""
    from viseme_editor.io.export import EXPORTERS

    return BASE_EXTENSIONS.get(fmt) or EXPORTERS[fmt].extension


def number(option: str, raw: str, *, low: float, low_open: bool, high: float | None = None, what: str = "") -> float:
    """`raw` as a finite float within the bounds, else a UsageError naming `option`."""
    try:
        value = float(raw)
    except (TypeError, ValueError):
        value = math.nan
    ok = math.isfinite(value) and (value > low if low_open else value >= low) and (high is None or value <= high)
    if not ok:
        bounds = f"{'>' if low_open else '>='} {low:g}" + (f" and <= {high:g}" if high is not None else "")
        raise UsageError(f"{option}: expected a number {bounds}{what}, got {raw!r}")
    return value


def whole_number(option: str, raw: str, *, low: int, high: float | None = None, what: str = "") -> int:
    value = number(option, raw, low=float(low), low_open=False, high=high, what=what)
    if value != int(value):
        raise UsageError(f"{option}: expected a whole number{what}, got {raw!r}")
    return int(value)


# ----------------------------------------------------------------------------- outputs


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """True when `a` and `b` name one file: the same inode when both exist (symlinks, hard links,
    ``./`` and ``../x/`` spellings), else the same resolved path (an output not written yet)."""
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return os.path.realpath(a) == os.path.realpath(b)
    except ValueError:  # a NUL in a path: no file has that name
        return False


def refuse_overwriting_inputs(output: str, inputs: Iterable[tuple[str, str | None]]) -> None:
    """UsageError when `output` is one of the (option, path) `inputs`: writing it would replace
    what the command reads, so nothing is read or written."""
    for option, path in inputs:
        if path and same_file(output, path):
            raise UsageError(f"-o {output} would overwrite {option} {path} (the same file); choose another output")


# ----------------------------------------------------------------------------- shared options


CONSTRAINT_DEFAULT = "1"  # the --constraint default: an editor project keeps its own constraint then


def add_solve_options(parser: argparse.ArgumentParser) -> None:
    """--fps, --visemes, --constraint, --distribute: how an input becomes curves."""
    parser.add_argument("--fps", metavar="N", default=None,
                        help="frame rate of the curves (default 30; a Papagayo or editor project: its own)")
    parser.add_argument("--visemes", metavar="SET.json", help="viseme set file (default: the bundled set)")
    parser.add_argument("--constraint", metavar="X", default=CONSTRAINT_DEFAULT,
                        help="global physical-limit scale: 1 = the set's limits, larger = tighter (damped), 0 = none")
    parser.add_argument("--distribute", action="store_true",
                        help="audio input: spread the transcript over the voiced regions instead of forced alignment")


DEFAULT_FPS = "30"


def fps_and_constraint(args: argparse.Namespace) -> tuple[float, float]:
    """The --fps (30 when not given: ``args.fps is None`` tells that it was not) and --constraint."""
    fps = number("--fps", DEFAULT_FPS if args.fps is None else args.fps, low=0.0, low_open=True, high=MAX_FPS,
                 what=" (frames per second)")
    constraint = number("--constraint", args.constraint, low=0.0, low_open=False)
    return fps, constraint


def add_speaker_option(parser: argparse.ArgumentParser) -> None:
    """--speaker: which speaker (MFA tier pair, Papagayo voice) of a multi-speaker INPUT to read."""
    parser.add_argument("--speaker", metavar="NAME|INDEX",
                        help="the speaker or voice to read from a file with several (a name, or its number "
                             "from 1; default: the one with the most speech, MFA; the first, Papagayo). "
                             "An unknown or ambiguous choice lists the file's speakers")


def add_format_option(parser: argparse.ArgumentParser, *, default: str | None, help: str,
                      images: bool = False) -> None:
    """--format: the text formats, and with ``images`` the image sequences (png: -o is a folder)."""
    parser.add_argument("--format", choices=formats() + (IMAGE_FORMATS if images else ()), default=default, help=help)


def add_image_options(parser: argparse.ArgumentParser) -> None:
    """Options of ``--format png`` (one image per frame into the folder -o)."""
    g = parser.add_argument_group("image options (--format png)")
    g.add_argument("--mouths", metavar="DIR", help="a folder of mouth drawings named by shape (Preston Blair "
                                                    "AI E O U etc L WQ MBP FV rest, or Rhubarb A-H X; PNG or SVG); "
                                                    "default: the parametric mouth")
    g.add_argument("--size", metavar="WxH", help="image size in pixels (default: 320x240, or the drawings' size)")
    g.add_argument("--background", metavar="COLOUR", default="transparent",
                   help="transparent (default), skin, or a colour (#rrggbb or a name)")


def image_options(args: argparse.Namespace) -> dict:
    """mouths (a MouthFolder or None), size (None: the default) and background from parsed arguments
    (usage errors)."""
    size = None
    if args.size is not None:
        from viseme_editor.mouth.png_sequence import parse_size

        try:
            size = parse_size(args.size)
        except ValueError as e:
            raise UsageError(f"--size: {e}".replace("size: ", "", 1)) from None
    background = (args.background or "transparent").strip()
    if background.lower() not in ("transparent", "skin"):
        from PySide6.QtGui import QColor

        if not QColor.isValidColorName(background):
            raise UsageError(f"--background: expected transparent, skin or a colour, got {args.background!r}")
    mouths = None
    if args.mouths is not None:  # read before the solve: a bad folder costs no solve
        from viseme_editor.mouth.folder import MouthFolder

        try:
            mouths = MouthFolder.load(args.mouths)
        except ValueError as e:
            raise UsageError(f"--mouths: {e}") from None
    return {"mouths": mouths, "size": size, "background": background}


def add_export_options(parser: argparse.ArgumentParser) -> None:
    """Options of the exporters (viseme_editor.io.export); each format uses the ones it needs."""
    g = parser.add_argument_group("export options")
    g.add_argument("--shapes", choices=("rhubarb", "preston_blair"),
                   help="moho-dat / rhubarb-json: the mouth drawings (default: preston_blair for moho-dat, "
                        "rhubarb for rhubarb-json)")
    g.add_argument("--hold", metavar="FRAMES", default="1",
                   help="moho-dat / rhubarb-json / png --mouths: minimum hold of a drawing")
    g.add_argument("--twos", action="store_true", help="moho-dat / rhubarb-json / png --mouths: animate on twos")
    g.add_argument("--tolerance", metavar="X", default="0.01", help="keys-json: largest error of the keys (default 0.01)")
    g.add_argument("--arkit-mapping", metavar="FILE", help="arkit-csv: parameter to blendshape mapping "
                                                          "(default: resources/export/arkit_mapping.json)")


def export_options(args: argparse.Namespace) -> dict:
    """The exporter keyword options from parsed arguments (usage errors for bad numbers)."""
    opts = {"min_hold": whole_number("--hold", args.hold, low=1, what=" (frames)"),
            "on_twos": bool(args.twos),
            "tolerance": number("--tolerance", args.tolerance, low=0.0, low_open=True),
            "arkit_mapping": args.arkit_mapping}
    if args.shapes:
        opts["shapes"] = args.shapes
    return opts
