"""Every column of every table the shipped studies write is described in docs/study-format.md.

The shipped results/ are what the README's figures and numbers come from; a column a user cannot look up is a
defect.  The doc's section "Columns of the tables" has one heading per table (backticked file names, `*` as a
wildcard) with a table whose first cell lists the backticked column names; "Common columns" apply everywhere.
"""

from __future__ import annotations

import csv
import fnmatch
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def documented_columns() -> dict[str, set[str]]:
    text = (ROOT / "docs" / "study-format.md").read_text(encoding="utf-8")
    section = text.split("## Columns of the tables", 1)[1]
    out: dict[str, set[str]] = {}
    current: list[str] = []
    for line in section.splitlines():
        if line.startswith("## "):
            break
        if line.startswith("### "):
            current = ["*"] if "Common columns" in line else re.findall(r"`([^`]+\.csv)`", line)
            for name in current:
                out.setdefault(name, set())
        elif line.startswith("| `") and current:
            first_cell = line.split("|")[1]
            for name in current:
                out[name].update(re.findall(r"`([^`]+)`", first_cell))
    return out


def test_every_written_column_is_documented():
    docs = documented_columns()
    tables = sorted((ROOT / "results").glob("*/*.csv"))
    assert tables, "no shipped results to check"
    missing = []
    for path in tables:
        with path.open(newline="", encoding="utf-8") as fh:
            header = next(csv.reader(fh))
        known = set(docs.get("*", set()))
        for pattern, cols in docs.items():
            if pattern != "*" and fnmatch.fnmatch(path.name, pattern):
                known |= cols
        missing += [f"{path.relative_to(ROOT)}: {c}" for c in header if c not in known]
    assert not missing, "undocumented columns (add them to docs/study-format.md):\n" + "\n".join(missing)
