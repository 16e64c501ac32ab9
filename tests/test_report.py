"""The thesis-vs-ours report renders every thesis table with well-formed rows."""

from puma_redundancy.app.report import render
from puma_redundancy.app.thesis import TABLES


def _rows(md: str, title: str) -> list[str]:
    block = md.split(title, 1)[1].split("\n\n", 2)[1]
    return [line for line in block.splitlines() if line.startswith("|")]


def test_every_thesis_table_and_row_is_in_the_report(batch_docs):
    pinv = {"pinv": batch_docs["pinv"], "obstacle_pinv": batch_docs["obstacle_pinv"]}
    md = render(pinv, {})
    for table, spec in TABLES.items():
        rows = _rows(md, f"### Table {table}:")
        header_cells = rows[0].replace("\\|", "").count("|")
        for line in rows:
            assert line.replace("\\|", "").count("|") == header_cells, line  # no broken Markdown row
        for row in spec["rows"]:
            assert any(line.startswith(f"| {row} |") for line in rows), (table, row)
    line = next(x for x in _rows(md, "### Table 2.1:") if x.startswith("| pseudo-inverse |"))
    assert "`pinv`" in line and "not implemented" not in line
    m = batch_docs["pinv"]["metrics"]
    assert f"{m['max_err_x_mm']:.3g}" in line  # our figure, from the plant run
    svd = next(x for x in _rows(md, "### Table 2.1:") if x.startswith("| SVD |"))
    assert "not implemented yet" in svd  # not in the docs given to render
    extra = _rows(md, "### Baselines and methods beyond the thesis")
    assert any("`obstacle_pinv`" in x for x in extra)
