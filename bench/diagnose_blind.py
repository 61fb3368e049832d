"""Blind matrix of the diagnose workflow: every visible catalogue effect x N seeds,
random magnitudes, whole catalogue as candidates; prints the hit rate (right effect
named and the position/pressure gap at least halved) and the median gap reduction.

    python bench/diagnose_blind.py [--seeds 3] [--jobs 2]

An evaluation run on demand (~1 min per case on 2 cores), not a test."""

import argparse
import tempfile
from pathlib import Path

import numpy as np

from eha_cosim.diagnose import Settings, diagnose, synthesize, write_measured
from eha_cosim.diagnose.blind import VISIBLE_IN, gap_halved, gap_reduction, random_effect


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    hits, cases, reductions = 0, 0, []
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        for eid, sc in VISIBLE_IN.items():
            for seed in range(a.seeds):
                m = d / f"blind_{eid}_{seed}.csv"
                write_measured(m, synthesize(sc, {eid: random_effect(eid, seed)}, seed=100 + seed))
                rep = diagnose(sc, [m], d / f"out_{eid}_{seed}",
                               Settings(jobs=a.jobs, model_dir=d / "models", fmu_dir=d / "fmus"), log=None)
                ok = rep["missing_effect"] == eid and gap_halved(rep["gap_before"], rep["gap_after"])
                hits += ok
                cases += 1
                reductions.append(gap_reduction(rep["gap_before"], rep["gap_after"]))
                print(f"{eid:24s} seed {seed}: named {rep['missing_effect']}, "
                      f"{'hit' if ok else 'MISS'}, gap reduction {reductions[-1]:.0%}", flush=True)
    print(f"blind hit rate {hits}/{cases} = {hits / cases:.0%}; median gap reduction "
          f"{np.median(reductions):.0%}")


if __name__ == "__main__":
    main()
