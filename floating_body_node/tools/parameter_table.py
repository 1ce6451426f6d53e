"""
The node's parameter reference as a Markdown table, generated from ``node/parameters.py``.

``SPECS`` is the one table of the node's parameters (name, default, range, read-only,
description); ``docs/node.md`` holds this table between the markers
``<!-- parameters:begin -->`` and ``<!-- parameters:end -->``, and
``test/test_docs_parameters.py`` fails when the two differ.  Regenerate with::

    .venv/bin/python -m floating_body_node.tools.parameter_table --write docs/node.md

Without ``--write`` the table is printed.  ROS-free: it imports the parameter table only.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Iterable, Sequence

from ..node.parameters import SPECS, ParameterSpec

__all__ = ["BEGIN", "END", "REGENERATE", "parameter_table", "table_in", "with_table", "main"]

BEGIN = "<!-- parameters:begin -->"
END = "<!-- parameters:end -->"
REGENERATE = ".venv/bin/python -m floating_body_node.tools.parameter_table --write docs/node.md"


def _number(value: float) -> str:
    """Format a number as a reader writes it in a YAML file (``0.05``, ``200000.0``, ``1e+09``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return repr(float(value))


def _default(spec: ParameterSpec) -> str:
    value = spec.default
    if value is None:
        return f"not set ({spec.kind_if_unset.replace('_', ' ')})"
    if isinstance(value, bool):
        return f"`{'true' if value else 'false'}`"
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, (list, tuple)):
        return "`[" + ", ".join(_number(v) for v in value) + "]`"
    return f"`{_number(value)}`"


def _range(spec: ParameterSpec) -> str:
    parts = []
    if spec.choices:
        parts.append(" or ".join(f"`{c}`" for c in spec.choices))
    if spec.minimum is not None or spec.maximum is not None:
        low = _number(spec.minimum) if spec.minimum is not None else ""
        high = _number(spec.maximum) if spec.maximum is not None else ""
        if low and high:
            parts.append(f"{low} to {high}")
        elif low:
            parts.append(f">= {low}")
        else:
            parts.append(f"<= {high}")
    if spec.length is not None:
        parts.append(f"{spec.length} values")
    return "; ".join(parts) if parts else "-"


def _cell(text: str) -> str:
    """Text safe inside a Markdown table cell."""
    return " ".join(text.split()).replace("|", "\\|")


def parameter_table(specs: Iterable[ParameterSpec] = SPECS) -> str:
    """
    Return the Markdown table of the node's parameters, one row per spec, in the order of ``SPECS``.

    Parameters
    ----------
    specs
        The parameter specifications (default: the node's ``SPECS``).

    Returns
    -------
    str
        The table (header, separator, one row per parameter), ending with a newline.

    """
    rows = ["| name | default | range | read-only | description |",
            "| --- | --- | --- | --- | --- |"]
    for spec in specs:
        rows.append(f"| `{spec.name}` | {_cell(_default(spec))} | {_cell(_range(spec))} | "
                    f"{'yes' if spec.read_only else 'no'} | {_cell(spec.description)} |")
    return "\n".join(rows) + "\n"


def table_in(text: str) -> str:
    """
    Return the text between the markers of ``text`` (without the newlines next to the markers).

    Raises
    ------
    ValueError
        If the markers are missing or out of order.

    """
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start:
        raise ValueError(f"no '{BEGIN}' ... '{END}' block")
    return text[start + len(BEGIN):end].strip("\n") + "\n"


def with_table(text: str, table: str) -> str:
    """Return ``text`` with the block between its markers replaced by ``table``."""
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start:
        raise ValueError(f"no '{BEGIN}' ... '{END}' block")
    return text[:start + len(BEGIN)] + "\n" + table + text[end:]


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table, or write it between the markers of a Markdown file."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--write", metavar="MARKDOWN", help="replace the table between the markers of this file")
    args = parser.parse_args(argv)
    table = parameter_table()
    if not args.write:
        sys.stdout.write(table)
        return 0
    path = Path(args.write)
    try:
        path.write_text(with_table(path.read_text(), table))
    except (OSError, ValueError) as exc:
        print(f"parameter_table: error: {path}: {exc}", file=sys.stderr)
        return 2
    print(f"wrote the parameter table ({len(SPECS)} parameters) into {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
