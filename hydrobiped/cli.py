"""``hydrobiped`` command line: one sub-command per module ``cmd_*``.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``.  Only the chosen command's module is imported, so
``hydrobiped --help`` is instant.  User errors (bad files, bad options, bad
data) print one line ``hydrobiped: error: ...`` and exit with code 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .errors import UserError

COMMANDS = {
    "walk": ("hydrobiped.cmd_walk", "walk the biped in MuJoCo with hydraulic hip-pitch joints"),
    "bench": ("hydrobiped.cmd_bench", "run a reference-bench experiment (valves-closed, sine, walking, ...)"),
    "replay": ("hydrobiped.cmd_replay", "simulate a measured dataset's inputs with the model"),
    "make-data": ("hydrobiped.cmd_make_data", "write a synthetic measured dataset"),
    "diagnose": ("hydrobiped.cmd_diagnose", "find what the model gets wrong on measured data"),
    "review": ("hydrobiped.cmd_review", "summarise a Rerun .rrd recording"),
    "view": ("hydrobiped.cmd_view", "watch a walk or a bench case live in MuJoCo's viewer"),
}


def _top_parser() -> argparse.ArgumentParser:
    lines = "\n".join(f"  {name:<10} {desc}" for name, (_, desc) in COMMANDS.items())
    return argparse.ArgumentParser(
        prog="hydrobiped",
        description="Hydraulic direct-drive biped simulation (pump-controlled "
                    "single-rod cylinder, passive flow compensation valve).",
        epilog=f"commands:\n{lines}\n\n'hydrobiped COMMAND --help' explains each.",
        formatter_class=argparse.RawDescriptionHelpFormatter)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    top = _top_parser()
    top.add_argument("command", nargs="?", help=argparse.SUPPRESS)
    if not argv or argv[0] in ("-h", "--help"):
        top.print_help()
        return 0 if argv else 2
    name = argv[0]
    if name not in COMMANDS:
        print(f"hydrobiped: error: unknown command {name!r} "
              f"(choose from {', '.join(COMMANDS)})", file=sys.stderr)
        return 2
    module_name, desc = COMMANDS[name]
    try:
        mod = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name == module_name:
            print(f"hydrobiped: error: command {name!r} is not available in this build",
                  file=sys.stderr)
            return 2
        raise
    parser = argparse.ArgumentParser(prog=f"hydrobiped {name}", description=desc,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    mod.add_arguments(parser)
    args = parser.parse_args(argv[1:])
    args.argv = ["hydrobiped", *argv]
    from .params import ModelFileError
    try:
        return int(mod.run(args) or 0)
    except (UserError, ModelFileError) as exc:
        print(f"hydrobiped: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hydrobiped: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:          # e.g. `hydrobiped ... | head`
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
