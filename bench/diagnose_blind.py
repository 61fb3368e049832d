"""Blind matrix of the diagnose workflow on data it did not make: the cells of
eha_cosim/diagnose/blind.py (fixed in docs/diagnose.md before the matrix was run) x
seeds 0, 1, 2; each case synthesised (the project's model with every uncertain parameter
drawn from its range, or the independent numpy rig of tests/plants), diagnosed with no
hint and the whole catalogue, scored right / wrong / unexplained / nothing missing.
Prints one line per case, the outcome per cell and the issue's four rates; writes the
rows as JSON (``--json``).

    PYTHONPATH=. python bench/diagnose_blind.py [--seeds 0,1,2] [--cells a,b] [--jobs 2]
        [--baseline] [--json out/diagnose/blind.json]

An evaluation run on demand (about 70 s per case on 2 cores), not a test."""

import argparse
import json
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from eha_cosim.diagnose import Settings, diagnose  # noqa: E402  (after the sys.path entry)
from eha_cosim.diagnose.blind import CELLS, SEEDS, make_case, rates, score  # noqa: E402
from eha_cosim.errors import InputError  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default=",".join(map(str, SEEDS)))
    ap.add_argument("--cells", default=None, help="comma list of cell names (default all)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument(
        "--baseline",
        action="store_true",
        help="give each case a healthy recording of the same plant (--baseline)",
    )
    ap.add_argument("--json", default=None)
    ap.add_argument(
        "--table",
        default=None,
        metavar="JSON",
        help="print the Markdown tables (per cell, rates) of an earlier run's --json and stop",
    )
    a = ap.parse_args()
    if a.table:
        print(markdown(json.loads(Path(a.table).read_text())["rows"]))
        return
    seeds = [int(s) for s in a.seeds.split(",")]
    cells = [c for c in CELLS if a.cells is None or c.name in a.cells.split(",")]
    rows = []
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        # seed-major: a partial run covers every cell
        for seed in seeds:
            for cell in cells:
                case = d / cell.name.replace("/", "_") / str(seed)
                truth = make_case(cell, seed, case, baseline=a.baseline)
                t0 = time.perf_counter()
                rep = diagnose(
                    ROOT / cell.scenario,
                    [truth["measured"]],
                    case / "out",
                    Settings(jobs=a.jobs, build=False),
                    log=None,
                    baseline=(case / "baseline.csv") if a.baseline else None,
                )
                wall = time.perf_counter() - t0
                outcome = score(truth, rep)
                rows.append(
                    {
                        "truth": truth,
                        "outcome": outcome,
                        "named": rep["missing_effect"],
                        "verdict_kind": rep["verdict_kind"],
                        "verdict": rep["verdict"],
                        "gap_remaining_channels": rep["gap_remaining_channels"],
                        "wall_s": wall,
                        "rss_cal": rep["rss_per_sample_by_channel"]["calibrated"],
                        "on_bound": rep["calibration"]["on_bound"],
                    }
                )
                mv = max(truth["moves"].values()) if truth["moves"] else 0.0
                if a.json:
                    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
                    Path(a.json).write_text(json.dumps({"rows": rows}, indent=1, default=str))
                print(
                    f"{cell.name:44s} seed {seed}: {outcome:15s} named {rep['missing_effect']}"
                    f" ({rep['verdict_kind']}); visible {truth['visible']} "
                    f"(moves {mv:.1f}x floor); {wall:.0f} s",
                    flush=True,
                )
    per = defaultdict(lambda: defaultdict(int))
    for r in rows:
        per[r["truth"]["cell"]][r["outcome"]] += 1
    print("\nper cell: right / wrong / unexplained / nothing_missing")
    for cell, c in per.items():
        print(
            f"  {cell:44s} {c['right']} / {c['wrong']} / {c['unexplained']} / "
            f"{c['nothing_missing']}"
        )
    rt = rates(rows)
    print(
        f"\nright names, visible catalogue effects: {rt['right_names_visible']:.0%} of "
        f"{rt['n_visible']} (target >= 90 %)"
    )
    print(f"wrong names, all cases: {rt['wrong_names']:.0%} of {rt['n_all']} (target <= 5 %)")
    print(
        f"false alarms, effect-free mismatched: {rt['false_alarms_effect_free']:.0%} of "
        f"{rt['n_effect_free']} (target <= 10 %)"
    )
    print(
        f"'unexplained', out-of-catalogue effects: {rt['unexplained_out_of_catalogue']:.0%} of "
        f"{rt['n_ooc']} (target >= 80 %)"
    )
    walls = sorted(r["wall_s"] for r in rows)
    print(f"median wall time per diagnosis {walls[len(walls) // 2]:.0f} s")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps({"rows": rows, "rates": rt}, indent=1, default=str))


def markdown(rows) -> str:
    """The per-cell outcome table and the four rates, as docs/diagnose.md shows them."""
    cells = {}
    for r in rows:
        cells.setdefault(r["truth"]["cell"], []).append(r)
    out = [
        "| cell | kind | right | wrong | unexplained | nothing missing | visible | named (by seed) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, rs in cells.items():
        n = {k: sum(x["outcome"] == k for x in rs) for k in ("right", "wrong", "unexplained")}
        nm = sum(x["outcome"] == "nothing_missing" for x in rs)
        kind = rs[0]["truth"]["kind"]
        vis = (
            f"{sum(x['truth']['visible'] for x in rs)}/{len(rs)}"
            if rs[0]["truth"]["effects"]
            else "—"
        )
        named = ", ".join(f"{x['truth']['seed']}: {x['named'] or '—'}" for x in rs)
        right = n["right"] if kind in ("catalogue", "pair") else "—"
        out.append(
            f"| {name} | {kind} | {right} | {n['wrong']} | {n['unexplained']} | {nm} | {vis} "
            f"| {named} |"
        )
    rt = rates(rows)
    walls = sorted(r["wall_s"] for r in rows)

    def frac(x, n):
        return f"{round(x * n)}/{n} = {x:.0%}" if n else "—"

    targets = (
        ("right names, visible catalogue effects", "right_names_visible", "n_visible", "≥", 0.9),
        ("wrong names, all cases", "wrong_names", "n_all", "≤", 0.05),
        (
            "false alarms, effect-free mismatched data",
            "false_alarms_effect_free",
            "n_effect_free",
            "≤",
            0.1,
        ),
        (
            '"unexplained", out-of-catalogue effects',
            "unexplained_out_of_catalogue",
            "n_ooc",
            "≥",
            0.8,
        ),
    )
    out += ["", "| rate | measured | target | met |", "|---|---|---|---|"]
    for label, key, n_key, op, target in targets:
        x, n = rt[key], rt[n_key]
        met = "—" if not n else ("yes" if (x >= target if op == "≥" else x <= target) else "**no**")
        out.append(f"| {label} | {frac(x, n)} | {op} {target:.0%} | {met} |")
    out += [
        "",
        f"{len(rows)} cases; wall time per diagnosis: median {walls[len(walls) // 2]:.0f} s "
        f"({walls[0]:.0f}–{walls[-1]:.0f} s).",
    ]
    return "\n".join(out)


if __name__ == "__main__":
    try:
        main()
    except InputError as e:  # e.g. the FMUs not built: say so, no traceback
        sys.exit(f"diagnose_blind: {e}")
