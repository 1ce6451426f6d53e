"""
The documents against the code: the parameter table of ``docs/node.md`` and the relative links.

- ``docs/node.md`` holds, between ``<!-- parameters:begin -->`` and ``<!-- parameters:end -->``,
  the table that :func:`floating_body_node.tools.parameter_table.parameter_table` generates from
  ``node/parameters.py``; the test fails when they differ and says the command that regenerates it.
- Every relative Markdown link of ``README.md``, ``docs/*.md`` and ``bench/RESULTS.md`` points at
  a file that exists, and a ``#fragment`` at a heading of that file (GitHub's anchors).
"""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import unquote

import pytest

from conftest import ROOT
from floating_body_node.node.parameters import SPECS
from floating_body_node.tools.parameter_table import REGENERATE, parameter_table, table_in, with_table

NODE_DOC = ROOT / "docs" / "node.md"
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), ROOT / "bench" / "RESULTS.md"]


LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)|!\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^(```|~~~).*?^\1", re.MULTILINE | re.DOTALL)


def test_parameter_table_in_node_doc_is_generated_from_specs():
    text = NODE_DOC.read_text()
    assert table_in(text) == parameter_table(), (
        f"the parameter table in docs/node.md differs from node/parameters.py; regenerate it with: {REGENERATE}")


def test_parameter_table_has_a_row_per_spec_with_its_range():
    rows = parameter_table().splitlines()[2:]
    assert [row.split("|")[1].strip().strip("`") for row in rows] == [spec.name for spec in SPECS]
    by_name = {row.split("|")[1].strip().strip("`"): row for row in rows}
    assert "| 0.005 to 0.5 | yes |" in by_name["time_step"]                # min, max, read-only
    assert "| `direct` or `ar` | yes |" in by_name["wave_forecast_method"]  # choices
    assert "| >= 1.0 | no |" in by_name["payload_mass"]                    # no maximum, run-time
    assert by_name["extra_damping"].split("|")[2].strip() == "not set (float list)"


def test_write_replaces_only_the_block_between_the_markers():
    text = "before\n<!-- parameters:begin -->\nold table\n<!-- parameters:end -->\nafter\n"
    new = with_table(text, parameter_table())
    assert new.startswith("before\n<!-- parameters:begin -->\n") and new.endswith("<!-- parameters:end -->\nafter\n")
    assert table_in(new) == parameter_table()
    with pytest.raises(ValueError):
        table_in("no markers")


def _anchor(heading: str) -> str:
    """Return the anchor GitHub gives a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = FENCE.sub("", path.read_text())
    return {_anchor(m.group(1)) for m in re.finditer(r"^#{1,6}\s+(.*?)\s*#*\s*$", text, re.MULTILINE)}


def _links(path: Path) -> list[str]:
    text = FENCE.sub("", path.read_text())
    text = re.sub(r"`[^`\n]*`", "", text)       # code spans are not links
    return [a or b for a, b in LINK.findall(text)]


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve(document):
    broken = []
    for target in _links(document):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):        # http:, https:, mailto:
            continue
        file_part, _, fragment = target.partition("#")
        path = (document.parent / unquote(file_part)).resolve() if file_part else document
        if not path.exists():
            broken.append(f"{target}: no file {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")
            continue
        if fragment and path.suffix == ".md" and fragment not in _anchors(path):
            broken.append(f"{target}: no heading '#{fragment}' in {path.relative_to(ROOT)}")
    assert not broken, f"{document.relative_to(ROOT)}: broken links:\n" + "\n".join(broken)
