"""Wall time of one full diagnosis (calibration + every catalogue effect + the pair
stage when it runs + the rebuild) on a 1 s scenario, both cores (jobs=2).

    python bench/diagnose.py [--jobs 2] [--scenario scenarios/step_inertia_load110.yaml]

A benchmark, not a test (target: <= 5 min on the 2-core machine; docs/diagnose.md)."""

import argparse
import tempfile
import time
from pathlib import Path

from eha_cosim.diagnose import Settings, diagnose, synthesize, write_measured

ROOT = Path(__file__).resolve().parent.parent


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "step_inertia_load110.yaml"))
    ap.add_argument("--effect", default="pump_low_speed_leakage")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    from eha_cosim.diagnose.synth import parse_effect_spec
    eid, vals = parse_effect_spec(a.effect)
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        m = d / "m.csv"
        write_measured(m, synthesize(a.scenario, {eid: vals}, seed=1))
        t0 = time.perf_counter()
        rep = diagnose(a.scenario, [m], d / "out", Settings(jobs=a.jobs, model_dir=d / "models",
                                                            fmu_dir=d / "fmus"), log=None)
        wall = time.perf_counter() - t0
    sims = sum(c["simulations"] for c in rep["candidates"] + rep["pairs"])
    print(f"diagnosis of {Path(a.scenario).name} ({eid} hidden): named {rep['missing_effect']}; "
          f"{len(rep['candidates'])} candidates, {len(rep['pairs'])} pairs, {sims} candidate "
          f"simulations; wall time {wall:.0f} s with jobs={a.jobs} (target <= 300 s)")


if __name__ == "__main__":
    main()
