"""
Record a bench's figures in ``bench/RESULTS.md``, with the command, the date and the machine.

Each bench script ends with::

    with tee_stdout() as printed:
        main()
    record_results("Bag writer", printed.getvalue(), command_line())

``record_results`` replaces the section ``## <section>`` of ``bench/RESULTS.md`` (from its
heading to the next ``## `` heading) or appends it, so a run keeps the figures of the other
benches.  ROS-free: the standard library only.
"""

from __future__ import annotations

import contextlib
import datetime
import io
import os
import platform
import re
import shlex
import sys
from pathlib import Path
from typing import Iterator, TextIO

RESULTS = Path(__file__).resolve().parent / "RESULTS.md"
ROOT = RESULTS.parent.parent
#: Environment variables shown before the command when they are set.
ENVIRONMENT = ("OMP_NUM_THREADS",)

HEADER = """# Benchmark results

The figures of the bench scripts under `bench/`, each with the command that made it, the date and
the machine (platform, CPU count, RAM). Every script replaces its own section when it runs
(`bench/results.py`); [docs/performance.md](../docs/performance.md) says what the figures mean.
"""


def machine() -> str:
    """Describe the machine in one line: platform, CPU count, RAM and Python (``Linux-6.8-x86_64, 2 CPUs, ...``)."""
    ram = ""
    try:
        ram_bytes = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
        ram = f", {ram_bytes / 2 ** 30:.1f} GB RAM"
    except (AttributeError, ValueError, OSError):
        pass
    return f"{platform.platform()}, {os.cpu_count()} CPUs{ram}, Python {platform.python_version()}"


def command_line(argv: list[str] | None = None) -> str:
    """Return the command that ran this script, as typed from the repository's root."""
    argv = list(sys.argv if argv is None else argv)
    script = Path(argv[0]).resolve()
    try:
        shown = script.relative_to(ROOT).as_posix()
    except ValueError:
        shown = argv[0]
    # the environment the figures depend on (bench_simulator.py's BLAS threads)
    env = [f"{name}={os.environ[name]}" for name in ENVIRONMENT if name in os.environ]
    return " ".join(env + [".venv/bin/python", shown] + [shlex.quote(a) for a in argv[1:]])


def _section_block(section: str, text: str, command: str, date: str, where: str) -> str:
    body = text.strip("\n")
    return (f"## {section}\n\n"
            f"Command: `{command}`\n"
            f"Measured {date} on {where}.\n\n"
            f"```\n{body}\n```\n")


def replace_section(document: str, section: str, block: str) -> str:
    """Return ``document`` with its ``## <section>`` replaced by ``block``, or ``block`` appended."""
    heading = re.compile(rf"^## {re.escape(section)}[ \t]*$", re.MULTILINE)
    found = heading.search(document)
    if found is None:
        return document.rstrip("\n") + "\n\n" + block
    following = re.compile(r"^## ", re.MULTILINE).search(document, found.end())
    end = following.start() if following else len(document)
    tail = document[end:]
    return document[:found.start()] + block + ("\n" + tail if tail else "")


def record_results(section: str, text: str, command: str, *, path: Path = RESULTS,
                   date: str | None = None, where: str | None = None) -> Path:
    """
    Write a bench's printed figures into the section ``## <section>`` of ``bench/RESULTS.md``.

    Parameters
    ----------
    section
        The section's title (its ``## `` heading), one per bench and mode.
    text
        The figures, as the bench printed them (kept verbatim in a code block).
    command
        The command that made them, as a user types it from the repository's root.
    path
        The results file (default ``bench/RESULTS.md``).
    date, where
        The date (default: today, UTC, ISO) and the machine (default: :func:`machine`).

    Returns
    -------
    Path
        The file written.

    """
    date = date or datetime.datetime.now(datetime.timezone.utc).date().isoformat()
    where = where or machine()
    document = path.read_text() if path.exists() else HEADER
    block = _section_block(section, text, command, date, where)
    new = replace_section(document, section, block)
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text(new)
    os.replace(tmp, path)
    print(f"(recorded in {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}, section '{section}')")
    return path


class _Tee(io.TextIOBase):
    """Writes to a stream and keeps a copy."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.copy = io.StringIO()

    def write(self, s: str) -> int:
        self.copy.write(s)
        return self.stream.write(s)

    def flush(self) -> None:
        self.stream.flush()

    def getvalue(self) -> str:
        return self.copy.getvalue()


@contextlib.contextmanager
def tee_stdout() -> Iterator[_Tee]:
    """Print as usual and keep a copy of everything printed (``.getvalue()``)."""
    tee = _Tee(sys.stdout)
    with contextlib.redirect_stdout(tee):
        yield tee


__all__ = ["RESULTS", "command_line", "machine", "record_results", "replace_section", "tee_stdout"]
