"""Shared pieces of the command line: checked argument types, the one JSON
writer, progress for long commands, option checks.

Conventions every command follows (README "Commands"):

* a bad option value is one line ``hydrobiped: error: ...`` and exit code 2
  (:class:`OneLineParser`, the range-checked ``type=`` functions below);
* JSON output is strict: NaN and infinities become ``null`` and numpy scalars
  and arrays become plain numbers and lists (:func:`json_text`);
* progress goes to stderr: a tqdm bar on a terminal, at most one plain line
  per 10 % in a log (not a TTY), nothing with ``--quiet`` (:class:`Progress`).

Only the standard library is imported at module level, so ``hydrobiped
--help`` stays instant; tqdm is imported when a bar is shown.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
from pathlib import Path

from hydrobiped.errors import UserError

__all__ = ["OneLineParser", "add_integrator_argument", "apply_integrator", "seed", "count", "number", "json_text", "print_json",
           "Progress", "reject_unused", "check_output", "check_suffix", "check_not_inputs",
           "SEED_MAX"]

SEED_MAX = 2 ** 32 - 1


# -- parser -----------------------------------------------------------------

class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are the project's one line on stderr
    (``hydrobiped: error: COMMAND: ...``) with exit code 2, no usage block."""

    def error(self, message):
        where = self.prog.removeprefix("hydrobiped").strip()
        self.exit(2, f"hydrobiped: error: {where + ': ' if where else ''}{message}\n")


# -- argument types -----------------------------------------------------------

def seed(text: str) -> int:
    """A random seed: an integer 0 .. 2**32 - 1 (0 is seed 0, not "default")."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer seed >= 0, got {text!r}") \
            from None
    if not 0 <= v <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"must be an integer seed in 0..{SEED_MAX}, got {v}")
    return v


def count(lo: int = 1, hi: int | None = None, what: str = "count"):
    """Type function: an integer ``lo <= v <= hi``."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer {what}, got {text!r}") \
                from None
        if v < lo or (hi is not None and v > hi):
            rng = f">= {lo}" if hi is None else f"in {lo}..{hi}"
            raise argparse.ArgumentTypeError(f"{what} must be {rng}, got {v}")
        return v
    parse.__name__ = what
    return parse


def number(lo: float = -math.inf, hi: float = math.inf, unit: str = "",
           lo_open: bool = False):
    """Type function: a finite float in ``[lo, hi]`` (``(lo, hi]`` with
    ``lo_open``); ``unit`` is named in the error."""
    u = f" {unit}" if unit else ""
    in_unit = f" ({unit})" if unit else ""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number{in_unit}, got {text!r}") \
                from None
        low_bad = v <= lo if lo_open else v < lo
        if not math.isfinite(v) or low_bad or v > hi:
            raise argparse.ArgumentTypeError(f"must be {_range_text(lo, hi, lo_open)}{u}, "
                                             f"got {text}")
        return v
    parse.__name__ = "number"
    return parse


def _range_text(lo: float, hi: float, lo_open: bool) -> str:
    low = f"{'>' if lo_open else '>='} {lo:g}"
    if math.isinf(hi):
        return low
    if math.isinf(lo):
        return f"<= {hi:g}"
    return f"in {lo:g}..{hi:g}" if not lo_open else f"{low} and <= {hi:g}"


# -- JSON (the writer is runlog.json_text) ------------------------------------

def json_text(obj, indent: int | None = 2, sort_keys: bool = False) -> str:
    """:func:`hydrobiped.runlog.json_text` (imported on use: ``runlog``
    imports numpy, which ``hydrobiped --help`` does not need)."""
    from hydrobiped.runlog import json_text as _json_text
    return _json_text(obj, indent=indent, sort_keys=sort_keys)


def print_json(obj, file=None) -> None:
    out = file if file is not None else sys.stdout
    print(json_text(obj), file=out, flush=True)


# -- progress ------------------------------------------------------------------

def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


class Progress:
    """Progress of a long command on stderr.

    ``update(done, note)`` sets the amount done out of ``total``;
    ``advance(note)`` adds one.  On a terminal a tqdm bar; otherwise (a log
    file, CI) one plain line each time a new 10 % is reached, so a run writes
    at most ten lines; ``quiet``: nothing.
    """

    def __init__(self, label: str, total: float, quiet: bool = False, stream=None,
                 unit: str = "it"):
        self.label, self.total = label, float(total)
        self.stream = stream if stream is not None else sys.stderr
        self.quiet = quiet
        self.done = 0.0
        self._decile = 0
        self._bar = None
        if not quiet and _isatty(self.stream):
            from tqdm import tqdm
            self._bar = tqdm(total=int(round(total)), desc=label, unit=unit, file=self.stream,
                             leave=True, dynamic_ncols=True)

    def update(self, done: float, note: str = "") -> None:
        done = min(max(float(done), self.done), self.total)
        if self._bar is not None:
            self._bar.update(int(round(done)) - self._bar.n)    # whole units on the bar
            if note:
                self._bar.set_postfix_str(note, refresh=True)
        elif not self.quiet and self.total > 0:
            dec = int(math.floor(10.0 * done / self.total + 1e-9))
            if dec > self._decile:
                self._decile = dec
                line = f"{self.label} {100.0 * done / self.total:3.0f}%"
                print(line + (f"  {note}" if note else ""), file=self.stream, flush=True)
        self.done = done

    def advance(self, note: str = "") -> None:
        self.update(self.done + 1.0, note)

    def counted(self, msg: str) -> None:
        """Callback for a study that reports ``"... i/N ..."`` once per item."""
        m = re.search(r"(\d+)/(\d+)", msg)
        if m and int(m.group(2)) > 0 and float(m.group(2)) != self.total:
            self.total = float(m.group(2))
            if self._bar is not None:
                self._bar.total = int(self.total)
        self.update(float(m.group(1)) if m else self.done + 1.0, msg)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


# -- option checks ---------------------------------------------------------------

def _given(value) -> bool:
    return value is not None and value is not False and value != []


def reject_unused(args, command: str, choice: str, used_by: dict[str, tuple[str, ...]]):
    """UserError when an option was given that ``choice`` does not use;
    ``used_by`` maps option ("--samples") to the choices that use it."""
    for opt, users in used_by.items():
        if choice not in users and _given(getattr(args, opt.lstrip("-").replace("-", "_"))):
            raise UserError(f"{opt} is not used by '{command} {choice}' "
                            f"(it applies to: {', '.join(users)})")


def check_output(option: str, path) -> None:
    """UserError now, before a long run, when ``path`` cannot be an output
    file: its directory is missing or not writable, or it is a directory.
    (The write itself still turns any later failure into a UserError.)"""
    if not path:
        return
    p = Path(path)
    d = p.parent if str(p.parent) else Path(".")
    if not d.is_dir():
        raise UserError(f"{option} {p}: output directory {d} does not exist")
    if p.is_dir():
        raise UserError(f"{option} {p}: is a directory, not an output file")
    if not os.access(d, os.W_OK | os.X_OK):
        raise UserError(f"{option} {p}: output directory {d} is not writable")


def check_suffix(option: str, path, suffix: str, what: str) -> None:
    if path is not None and not str(path).endswith(suffix):
        raise UserError(f"{option} {path}: the {what} file name must end in {suffix}")


def _same(a, b) -> bool:
    pa, pb = Path(a), Path(b)
    try:
        if pa.exists() and pb.exists():
            return pa.samefile(pb)
    except OSError:
        return False
    return pa.resolve() == pb.resolve()


def check_not_inputs(outputs: dict[str, object], inputs: dict[str, object]) -> None:
    """UserError when an output file is one of the inputs (it would be
    overwritten) or two outputs are the same file."""
    outs = [(k, v) for k, v in outputs.items() if v]
    ins = [(k, v) for k, v in inputs.items() if v]
    for i, (ko, o) in enumerate(outs):
        for ki, inp in ins:
            if _same(o, inp):
                raise UserError(f"{ko} {o}: is the input {ki}; refusing to overwrite it")
        for ko2, o2 in outs[i + 1:]:
            if _same(o, o2):
                raise UserError(f"{ko} and {ko2} name the same file {o}")


def add_integrator_argument(p) -> None:
    """``--integrator explicit|implicit`` (docs/circuit.md, "Integrators")."""
    p.add_argument("--integrator", choices=["explicit", "implicit"],
                   help="the circuit's integrator: explicit (Heun, 25 us sub-steps, the "
                        "reference) or implicit (TR-BDF2, 1 ms); default: the model file's "
                        "integration.implicit_substep_s (0: explicit)")


def apply_integrator(model, args):
    """``model`` with the integrator ``--integrator`` names (unchanged without it)."""
    name = getattr(args, "integrator", None)
    if name is None:
        return model
    from hydrobiped.hydraulics.circuit import with_integrator
    return with_integrator(model, name)
