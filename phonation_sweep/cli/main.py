"""The one registry of commands (REGISTRARS), the parser and ``main``.

Each subcommand is added by a ``register_*`` function in ``REGISTRARS``; its handler returns an
exit code.  Bad input (ParameterError, StudyError, unknown preset, malformed --set) prints one
line ``error: ...`` to stderr and exits with code 2, never a traceback.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Callable

from ..physics.params import ParameterError
from .common import UsageError
from .parameters import register_calibrate, register_params, register_presets
from .runs import register_audio, register_figures, register_measures
from .sensitivity import register_sensitivity
from .solve import register_bifurcation, register_locus, register_simulate, register_threshold
from .sweeps import register_export, register_plot, register_sweep, register_verify
from .tier import add_jit_option, decide_tier


#: every command, in the order of ``--help``: add a new command's register_* here
REGISTRARS: list[Callable] = [
    register_params,
    register_simulate,
    register_threshold,
    register_calibrate,
    register_sweep,
    register_plot,
    register_locus,
    register_measures,
    register_audio,
    register_figures,
    register_bifurcation,
    register_presets,
    register_export,
    register_sensitivity,
    register_verify,
]


class _DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Appends ``(default: X)`` to every option with a value default; flags and options whose
    default is None (their help says what happens) are left as written."""

    def _get_help_string(self, action):
        if action.default is None or isinstance(action.default, bool) or "(default" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose --help shows every option's default (subcommands inherit it)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _DefaultsFormatter)
        super().__init__(*args, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    parser = _Parser(
        prog="phonation-sweep",
        description="Phonation threshold and vocal-fold vibration (Sidlof & Horacek 2005 model).")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for reg in REGISTRARS:
        reg(sub)
    for command in sub.choices.values():     # every command takes --jit (cli/tier.py)
        add_jit_option(command)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        decide_tier(args, entry=argv is None)   # before any kernel module is imported
        return int(args.func(args) or 0)
    except (ParameterError, UsageError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:     # output piped into e.g. head, which closed early: not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except BaseException as exc:
        if _interrupted(exc):   # Ctrl-C, also when it arrived inside compiled code or a worker
            return _report_interrupt()
        if getattr(exc, "user_facing", False):  # library errors (StudyError, MapError, ...)
            print(f"error: {exc}", file=sys.stderr)
            return int(getattr(exc, "exit_code", 2))   # 1: a run that failed part-way, a damaged cube
        if isinstance(exc, (FileExistsError, NotADirectoryError)) and exc.filename:
            print(f"error: cannot write under {exc.filename!r}: a path component is a file, not a directory",
                  file=sys.stderr)  # an output path whose parent is a file
            return 2
        if isinstance(exc, OSError) and exc.filename:
            print(f"error: {exc.filename}: {exc.strerror or exc}", file=sys.stderr)
            return 2
        raise


def _interrupted(exc: BaseException) -> bool:
    from ..io.interrupts import caused_by_interrupt

    return caused_by_interrupt(exc)


def _report_interrupt() -> int:
    """One line, exit code 130 (the local cluster's shutdown already ignores a second Ctrl-C)."""
    print("interrupted", file=sys.stderr, flush=True)
    return 130
