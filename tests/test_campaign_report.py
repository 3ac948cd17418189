"""``dmfb report``: its sums recomputed from the rows by hand, embedded plots, bad input."""

from __future__ import annotations

import json
import re

from dmfb.cli import main
from dmfb.commands.report import summary


def _rows():
    rows = []
    for k, (label, t, lb, status) in enumerate([
            ("astar", 30, 28, "ok"), ("astar", 20, 20, "ok"), ("astar", None, 20, "unrouted"),
            ("iaca", 29, 28, "ok"), ("iaca", 20, 20, "ok"), ("iaca", None, None, "timeout")]):
        rows.append({"task": str(k), "kind": "route", "suite": "assays", "problem": f"p{k % 3}",
                     "label": label, "solver": label, "seed": 0, "status": status,
                     "latest_arrival": t, "lower_bound": lb,
                     "gap": None if t is None or lb is None else t - lb, "cells": 10,
                     "cpu_s": 1.0 + k, "wall_s": 2.0, "reason": ""})
    return rows


def test_summary_sums_by_hand():
    lines = {d["solver"]: d for d in summary(_rows())}
    assert lines["astar"]["sum T"] == 50 and lines["iaca"]["sum T"] == 49
    assert lines["astar"]["gap %"] == round(100 * 2 / 48, 1)
    assert lines["iaca"]["gap %"] == round(100 * 1 / 48, 1)
    assert (lines["astar"]["unrouted"], lines["iaca"]["failed"]) == (1, 1)
    assert lines["astar"]["CPU s"] == 1 + 2 + 3


def test_report_page_embeds_its_plots(tmp_path, capsys):
    res = tmp_path / "r.jsonl"
    res.write_text("".join(json.dumps(r) + "\n" for r in _rows()))
    out = tmp_path / "report.html"
    assert main(["report", str(res), "-o", str(out)]) == 0
    page = out.read_text()
    assert len(re.findall(r'src="data:image/png;base64,', page)) == 2
    assert not re.search(r'(src|href)="https?:', page)
    assert "Failed tasks" in page and "timeout" in page
    assert main(["report", str(tmp_path / "none.jsonl"), "-o", str(out)]) == 2
    res.write_text("{bad\n{}\n")
    assert main(["report", str(res), "-o", str(tmp_path / "x.html")]) == 2
    assert not (tmp_path / "x.html").exists()
