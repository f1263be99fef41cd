"""``hydrobiped`` command line: one sub-command per module ``cmd_*``.

Each command module defines ``add_arguments(parser)`` and ``run(args) ->
int``; its one-line description is in ``COMMANDS``.  Only the chosen command's module is imported, so
``hydrobiped --help`` is instant.  User errors (bad files, bad options, bad
data) print one line ``hydrobiped: error: ...`` and exit with code 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from hydrobiped.cli.args import OneLineParser
from hydrobiped.errors import UserError

COMMANDS = {
    "walk": ("hydrobiped.cli.walk", "walk the biped in MuJoCo with hydraulic hip-pitch joints"),
    "bench": ("hydrobiped.cli.bench", "run a reference-bench experiment (valves-closed, sine, walking, ...)"),
    "replay": ("hydrobiped.cli.replay", "simulate a measured dataset's inputs with the model"),
    "make-data": ("hydrobiped.cli.make_data", "write a synthetic measured dataset"),
    "diagnose": ("hydrobiped.cli.diagnose", "find what the model gets wrong on measured data"),
    "review": ("hydrobiped.cli.review", "summarise a Rerun .rrd recording"),
    "sweep": ("hydrobiped.cli.sweep", "run a study (sweeps, Monte Carlo, gain search) on Ray"),
    "view": ("hydrobiped.cli.view", "watch a walk or a bench case live in MuJoCo's viewer"),
}

# commands that never render with MuJoCo (no offscreen Renderer, no viewer)
HEADLESS = frozenset({"walk"})
# commands whose process never needs pyarrow's pandas support (see
# recording.pandas_free_arrow); not sweep (Ray, Parquet)
PANDAS_FREE = frozenset({"walk", "bench"})


def _import_mujoco_headless() -> None:
    """Import MuJoCo with its OpenGL probe off (``MUJOCO_GL=disable``: its
    import then skips loading GLFW, about 0.1 s of a walk's start-up).  The
    variable is removed again at once, so nothing started later (a viewer, a
    subprocess) inherits it; a value the user set is left alone."""
    if "mujoco" in sys.modules or "MUJOCO_GL" in os.environ:
        return
    os.environ["MUJOCO_GL"] = "disable"
    try:
        import mujoco  # noqa: F401
    except ImportError:
        pass                       # reported by the command that needs it
    finally:
        del os.environ["MUJOCO_GL"]


def _top_parser() -> argparse.ArgumentParser:
    lines = "\n".join(f"  {name:<10} {desc}" for name, (_, desc) in COMMANDS.items())
    return argparse.ArgumentParser(
        prog="hydrobiped",
        description="Hydraulic direct-drive biped simulation (pump-controlled "
                    "single-rod cylinder, passive flow compensation valve).",
        epilog=f"commands:\n{lines}\n\n'hydrobiped COMMAND --help' explains each; "
               "'hydrobiped --version' prints the version.",
        formatter_class=argparse.RawDescriptionHelpFormatter)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    top = _top_parser()
    top.add_argument("command", nargs="?", help=argparse.SUPPRESS)
    if not argv or argv[0] in ("-h", "--help"):
        top.print_help()
        return 0 if argv else 2
    if argv[0] in ("-V", "--version"):
        return _run(lambda: print(f"hydrobiped {_version()}"))
    name = argv[0]
    if name not in COMMANDS:
        print(f"hydrobiped: error: unknown command {name!r} "
              f"(choose from {', '.join(COMMANDS)})", file=sys.stderr)
        return 2
    module_name, desc = COMMANDS[name]
    if name in HEADLESS:
        _import_mujoco_headless()
    mod = importlib.import_module(module_name)
    parser = OneLineParser(prog=f"hydrobiped {name}", description=desc,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    mod.add_arguments(parser)
    try:
        args = parser.parse_args(argv[1:])
    except SystemExit as exc:        # --help (0) or a bad option (2, one line printed)
        return int(exc.code or 0)
    args.argv = ["hydrobiped", *argv]
    if name in PANDAS_FREE:
        from hydrobiped.record.recording import pandas_free_arrow
        pandas_free_arrow()
    return _run(lambda: mod.run(args))


def _version() -> str:
    from hydrobiped import __version__
    return __version__


def _run(fn) -> int:
    """Call ``fn`` (a command), turning user errors into the one-line message
    and exit code 2."""
    from hydrobiped.params import ModelFileError
    try:
        rc = int(fn() or 0)
        sys.stdout.flush()          # a full disk behind stdout fails here, not at exit
        return rc
    except (UserError, ModelFileError) as exc:
        print(f"hydrobiped: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hydrobiped: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:          # e.g. `hydrobiped ... | head`
        _drop_stdout()
        return 0
    except OSError as exc:           # e.g. stdout on a full disk
        _drop_stdout()
        where = exc.filename or "cannot write the output"
        print(f"hydrobiped: error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return 2


def _drop_stdout() -> None:
    """Point stdout at /dev/null so the exit-time flush cannot fail again."""
    import os
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    sys.exit(main())
