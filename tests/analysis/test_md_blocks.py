"""Markdown blocks against the hand-written page: one blank line between blocks, none at the ends."""

from __future__ import annotations

from armtune.analysis.tables import md_blocks, md_table


def test_blocks_are_separated_by_one_blank_line():
    table = md_table(["a"], [[1]])
    got = md_blocks("# Title", None, ["line 1", "line 2"], [], "## Section", table)
    assert got == ["# Title", "", "line 1", "line 2", "", "## Section", "", "| a |", "|---|", "| 1 |"]
    assert "\n".join([*got, ""]).endswith("| 1 |\n")
    assert md_blocks() == [] and md_blocks(None, []) == []
    assert md_blocks("", "x") == ["", "", "x"]
