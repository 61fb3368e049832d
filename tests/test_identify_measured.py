"""Identification on recordings (eha-cosim identify --scenario --measured, issue 11 part 2):
column/unit mapping and resampling, the normalised coordinates, and two identifications:

* on data the model did not make: tests/plants/independent_rig.py (a scipy/numpy rig that
  shares no code with the project) with its uncertain parameters drawn, fitted on one
  experiment, validated on a recording of another (held-out);
* on our own model with one parameter changed (synth --set): the changed parameter is
  recovered within ±2σ.

Each identification runs a 0.6 s scenario with a handful of parameters and a budget of
simulations (~10-20 s each on a free core)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from eha_cosim.errors import InputError
from eha_cosim.identify.measured import Coordinates, effective_samples, noise_floor
from eha_cosim.identify.recording import (
    load_mapping,
    parse_columns,
    read_recording,
    resample,
    uniform_grid,
)
from eha_cosim.scenario import HeldTable

ROOT = Path(__file__).resolve().parents[1]
LOAD = ROOT / "scenarios" / "diagnose" / "load110_short.yaml"
LOAD_B = ROOT / "scenarios" / "diagnose" / "load110_short_b.yaml"


# ---------------------------------------------------------------------------------------
# mapping, units, resampling


def _foreign_csv(path, t, x_m, p_pa, sep=","):
    """A recording as another logger writes it: own names, ms, µm... kPa."""
    rows = [f"t_ms{sep}pos{sep}pA_kPa{sep}ref[mm]"]
    for ti, xi, pi in zip(t, x_m, p_pa):
        rows.append(f"{ti * 1e3:.6f}{sep}{xi * 1e6:.6f}{sep}{pi / 1e3:.6f}{sep}0")
    path.write_text("\n".join(rows) + "\n")


def test_columns_option_and_mapping_file(tmp_path):
    m = parse_columns("time=t_ms[ms], x=pos[um],p_a=pA_kPa[kPa]")
    assert m == {"time": ("t_ms", "ms"), "x": ("pos", "um"), "p_a": ("pA_kPa", "kPa")}
    f = tmp_path / "map.yaml"
    f.write_text("time: t_ms [ms]\nx: {column: pos, unit: um}\np_a: pA_kPa[kPa]\n")
    assert load_mapping(f) == m
    with pytest.raises(InputError, match="unknown channel 'pos_x'"):
        parse_columns("pos_x=pos")
    with pytest.raises(InputError, match="expected CHANNEL=COLUMN"):
        parse_columns("x")
    f.write_text("x: {col: pos}\n")
    with pytest.raises(InputError, match="expected {column"):
        load_mapping(f)


def test_read_recording_maps_names_and_units(tmp_path):
    t = np.linspace(0, 0.1, 51)
    _foreign_csv(tmp_path / "r.csv", t, 1e-3 * np.sin(30 * t) + 1e-3, 4e6 + 0 * t)
    rec = read_recording(
        tmp_path / "r.csv", parse_columns("time=t_ms[ms],x=pos[um],p_a=pA_kPa[kPa],x_ref=ref")
    )
    assert rec.time[-1] == pytest.approx(0.1)
    assert rec.signals["x"][10] == pytest.approx(1e-3 * np.sin(30 * t[10]) + 1e-3, rel=1e-6)
    assert rec.signals["p_a"][0] == pytest.approx(4e6)
    assert rec.signals["x_ref"][0] == 0.0  # the header's own unit [mm]
    assert rec.outputs == ["x", "p_a"]


@pytest.mark.parametrize(
    "mapping, message",
    [
        ("time=t_ms[ms],x=posx[um]", "no column 'posx' for channel x"),
        ("time=t_ms[ms],x=pos[bar]", "unit [bar] for channel x is"),
        ("time=t_ms[ms],x=pos[um],x_ref=ref[mm]", "already has the unit [mm] in its header"),
        ("time=t_ms[ms],x_ref=ref", "no output channel to compare"),
        ("time=t_ms[ms],p_a=ref", "column 'ref' has the unit [mm]"),
    ],
)
def test_mapping_errors_name_the_file_and_column(tmp_path, mapping, message):
    t = np.linspace(0, 0.1, 51)
    _foreign_csv(tmp_path / "r.csv", t, 0 * t, 0 * t)
    with pytest.raises(InputError, match=__import__("re").escape(message)) as e:
        read_recording(tmp_path / "r.csv", parse_columns(mapping))
    assert e.value.file.endswith("r.csv")


def test_resample_averages_a_faster_recording_and_interpolates_a_slower_one():
    rng = np.random.default_rng(0)
    grid = uniform_grid(0.0, 1.0, 1000.0)
    # 10 kHz, non-uniform, a ramp plus white noise: the cell means keep the ramp and cut
    # the noise by ~sqrt(10)
    t = np.sort(rng.uniform(0, 1, 10000))
    y = 2.0 * t + rng.normal(0, 1e-2, t.size)
    out = resample(t, y, grid)
    inner = slice(1, -1)
    err = out[inner] - 2.0 * grid[inner]
    assert np.sqrt(np.mean(err**2)) < 1e-2 / math.sqrt(10) * 1.5
    # 300 Hz, jittered: linear interpolation is exact on a ramp
    t = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 300)]))
    assert np.max(np.abs(resample(t, 2.0 * t, grid) - 2.0 * grid)) < 1e-12


def test_held_table_holds_each_sample_until_the_next():
    h = HeldTable([0.0, 0.1, 0.3], [1.0, 2.0, 3.0])
    assert list(h._eval(np.array([0.0, 0.05, 0.1, 0.2999, 0.3, 1.0]))) == [1, 1, 2, 2, 3, 3]


def test_noise_floor_and_effective_samples():
    rng = np.random.default_rng(1)
    t = np.arange(2000) * 1e-3
    y = 0.01 * np.sin(2 * np.pi * 3 * t) + rng.normal(0, 1e-4, t.size)
    assert noise_floor(y) == pytest.approx(1e-4, rel=0.15)
    assert effective_samples(rng.normal(size=2000)) > 1500
    assert effective_samples(np.sin(2 * np.pi * 2 * t)) < 100


def test_coordinates_round_trip_and_prior_scale():
    from eha_cosim.eha.uncertain import select

    ps = tuple(select(["Hydraulics.beta", "Hydraulics.eta_mech", "LoadBench.M_lever"]))
    c = Coordinates(ps, tuple(p.nominal for p in ps))
    lo, hi = c.bounds()
    # the range is ±2 prior σ in the parameter's scale, measured from the nominal
    assert hi[0] - lo[0] == pytest.approx(4.0) and hi[1] - lo[1] == pytest.approx(4.0)
    assert lo[2] == 0.0  # M_lever's nominal 0 is its lower bound
    v = c.values([0.3, -0.7, 1.1])
    assert c.z(v) == pytest.approx([0.3, -0.7, 1.1])
    assert c.values(hi + 1)["Hydraulics.beta"] == ps[0].upper  # clamped to the range


def test_parameters_file_is_read_by_run(tmp_path):
    from eha_cosim.runner import load_parameters_file

    f = tmp_path / "p.yaml"
    f.write_text("parameters:\n  Servomotor.Kp_w: 0.7\n  Hydraulics.V_dead: 12 ml\n")
    assert load_parameters_file(f) == {"Servomotor.Kp_w": 0.7, "Hydraulics.V_dead": "12 ml"}
    f.write_text("Servomotor.Kp_w: 0.7\n")
    with pytest.raises(InputError, match="expected one mapping 'parameters:"):
        load_parameters_file(f)
    f.write_text("parameters:\n  Kp_w: 0.7\n")
    with pytest.raises(InputError, match="expected a name FMU.var"):
        load_parameters_file(f)


# ---------------------------------------------------------------------------------------
# identification on data from the independent rig (held-out: another experiment)


@pytest.fixture(scope="module")
def rig_recordings(tmp_path_factory):
    from tests.plants import independent_rig as rig

    d = tmp_path_factory.mktemp("rig")
    truth = rig.sample_uncertain(np.random.default_rng([3, 1]))
    for name, sc, seed in (("a", LOAD, 3), ("b", LOAD_B, 4)):
        rig.write_csv(d / f"{name}.csv", rig.simulate(str(sc), truth, noise=True, seed=seed))
    return d, truth


@pytest.fixture(scope="module")
def rig_identified(rig_recordings):
    """Fitted on load110_short, judged on load110_short_b (other step, other load, other
    noise), both recorded from the independent rig with drawn parameters.  The whole
    uncertain set with the default budget, as the command fits when given no options
    (22 parameters, 736 simulations; until 2026-12-25 five chosen ones in 50)."""
    from eha_cosim.identify.workflow import identify_measured

    d, truth = rig_recordings
    rep = identify_measured(
        LOAD,
        [d / "a.csv"],
        [f"{d / 'b.csv'}@{LOAD_B}"],
        parameters=None,
        out_dir=d / "out",
        plots=False,
        log=None,
    )
    held = next(v for v in rep["validation"].values() if v["role"] == "held-out")
    ratios = {ch: v["identified"] / v["nominal"] for ch, v in held["nrmse"].items()}
    print("held-out NRMSE identified/nominal:", {k: round(v, 3) for k, v in ratios.items()})
    return rep, held, ratios


def test_identification_on_the_independent_rig_improves_the_held_out_pressures(rig_identified):
    """Requirement: the identified model's NRMSE on every pressure of the held-out
    recording is at most 80 % of the nominal model's (measured 2026-12-25: p_a 14 %,
    p_b 9 %; with 300 simulations 76 % and 72 %; with the five parameters fitted before
    in 50, 87 % and 81 %)."""
    rep, held, ratios = rig_identified
    for ch in ("p_a", "p_b"):
        assert ratios[ch] <= 0.8, (ch, held["nrmse"][ch])


def test_identification_on_the_independent_rig_reads_back_the_dead_volume(
    rig_recordings, rig_identified
):
    """Read-back: the dead volume within 25 % of the rig's drawn one (the rig has its own
    formulation of the chamber, with a pressure-dependent bulk modulus). Measured
    2026-12-25: 19.4 ml against 16.7 ml; with 300 simulations 9.8 ml, with the five
    parameters fitted before 7.6 ml."""
    _d, truth = rig_recordings
    rep, _held, _ratios = rig_identified
    rows = {r["name"]: r for r in rep["parameters"]}
    assert rows["Hydraulics.V_dead"]["identified"] == pytest.approx(truth.V_dead, rel=0.25)


def test_identification_on_the_independent_rig_improves_a_held_out_experiment(
    rig_recordings, rig_identified
):
    """Held-out: the identified model's NRMSE on x of the held-out recording is at most
    80 % of the nominal model's (the nominal rig differs from ours in structure too,
    README of tests/plants, so the gap cannot close to the noise); the pressures:
    the test above.  Read-back of the parameters both models mean alike."""
    d, truth = rig_recordings
    rep, held, ratios = rig_identified
    assert ratios["x"] <= 0.8, ("x", held["nrmse"]["x"])
    rows = {r["name"]: r for r in rep["parameters"]}
    # read-back against the rig's drawn values where the two models mean the same thing:
    # the accumulator pressure
    assert rows["Hydraulics.p_acc0"]["identified"] == pytest.approx(truth.p_acc0, rel=0.02)
    # (V_dead: the test above)
    # the report's identifiability part is complete
    for r in rep["parameters"]:
        assert r["minus_1sigma"] <= r["identified"] <= r["plus_1sigma"]
        assert 0 < r["posterior_over_prior_sigma"] <= 1.0 + 1e-9
        assert r["determined"] == (
            r["posterior_over_prior_sigma"] < 1 / 3 and r["on_bound"] is None
        )
    from eha_cosim.identify.measured import parameters_for

    n = len(rep["parameters"])
    assert n == len(parameters_for(None))  # the whole uncertain set
    assert sorted(r["sensitivity_rank"] for r in rep["parameters"]) == list(range(1, n + 1))
    m = np.array(rep["correlation"]["matrix"])
    assert m.shape == (n, n) and np.allclose(np.diag(m), 1.0) and np.allclose(m, m.T)
    on_disk = json.loads((d / "out" / "report.json").read_text())
    assert on_disk["parameters"] == rep["parameters"]


# ---------------------------------------------------------------------------------------
# our own model, one parameter changed: recovered within ±2σ; the whole command


def _foreign_copy(src: Path, dst: Path, keep: float, seed: int):
    """A 5 kHz project-format recording rewritten as another logger would: other names and
    units, and a non-uniform clock (a random ``keep`` fraction of the samples, ~2.5 kHz)
    that also stamps every change of a command (log on change)."""
    from eha_cosim.eha import CHANNELS
    from eha_cosim.results.csvio import read_csv

    r = read_csv(src, channels=CHANNELS)
    rng = np.random.default_rng(seed)
    change = np.zeros(r.time.size, bool)
    for c in ("x_ref", "T_ext"):
        change[1:] |= np.diff(r.signals[c]) != 0
    take = (rng.uniform(size=r.time.size) < keep) | change
    take[[0, -1]] = True
    sig = {k: v[take] for k, v in r.signals.items()}
    cols = {
        "zeit_ms": r.time[take] * 1e3,
        "sollwert_um": sig["x_ref"] * 1e6,
        "last_Nm": sig["T_ext"],
        "weg_um": sig["x"] * 1e6,
        "drehzahl": sig["w"] * 60 / (2 * np.pi),
        "pA_kPa": sig["p_a"] / 1e3,
        "pB_kPa": sig["p_b"] / 1e3,
    }
    lines = [";".join(cols)]
    lines += [";".join(f"{cols[k][i]:.9g}" for k in cols) for i in range(cols["zeit_ms"].size)]
    dst.write_text("\n".join(lines) + "\n")


COLUMNS = (
    "time=zeit_ms[ms],x_ref=sollwert_um[um],T_ext=last_Nm[N.m],x=weg_um[um],"
    "w=drehzahl[rpm],p_a=pA_kPa[kPa],p_b=pB_kPa[kPa]"
)


def test_own_model_one_parameter_changed_is_recovered_through_the_command(tmp_path, fmu_dir):
    """Read-back: synth (the project's own model) with Servomotor.Kp_w at 0.32 instead of
    0.4537 (-29 %, inside its range) and the thesis noise, written in a foreign format
    (semicolons, other names, ms/µm/kPa/rpm, a ~2.5 kHz non-uniform clock), identified
    through the CLI with Kp_w, Ki_w and tau_mech free: Kp_w must come back within ±2σ
    and be determined by the data; the others, unchanged, near nominal (below); the
    held-out recording (load110_short_b) must not get worse and x must improve."""
    from eha_cosim.cli import main
    from eha_cosim.diagnose import synthesize, write_measured
    from eha_cosim.runner import load_parameters_file, run_scenario

    true_kp = 0.32
    servomotor_mo = ROOT / "modelica" / "EHA" / "Servomotor.mo"
    source_before = servomotor_mo.read_bytes()
    for name, sc, seed in (("a", LOAD, 11), ("b", LOAD_B, 12)):
        write_measured(
            tmp_path / f"{name}_5k.csv",
            synthesize(sc, None, seed=seed, parameters={"Servomotor.Kp_w": true_kp}, fs=5000.0),
        )
        _foreign_copy(tmp_path / f"{name}_5k.csv", tmp_path / f"{name}.csv", 0.5, seed)
    out = tmp_path / "out"
    rc = main(
        [
            "identify",
            "--scenario",
            str(LOAD),
            "--measured",
            str(tmp_path / "a.csv"),
            "--held-out",
            f"{tmp_path / 'b.csv'}@{LOAD_B}",
            "--columns",
            COLUMNS,
            "--parameters",
            "Kp_w,Ki_w,tau_mech",
            "--max-evaluations",
            "80",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["channels"] == ["x", "w", "p_a", "p_b"]
    assert not rep["sampling"]["a.csv"]["uniform"]
    rows = {r["name"]: r for r in rep["parameters"]}
    kp = rows["Servomotor.Kp_w"]
    print({k: (r["identified"], r["minus_1sigma"], r["plus_1sigma"]) for k, r in rows.items()})
    half = (kp["plus_1sigma"] - kp["minus_1sigma"]) / 2
    lo = kp["identified"] - 2 * (kp["identified"] - kp["minus_1sigma"])
    hi = kp["identified"] + 2 * (kp["plus_1sigma"] - kp["identified"])
    assert lo <= true_kp <= hi, (kp["identified"], half)
    assert kp["determined"]
    # the unchanged ones stay at their nominal values within ±3σ: the σ are the white-noise
    # bound and the synthetic LVDT noise carries a coherent 73 Hz tone (half its power),
    # so they are optimistic (measured here: Ki_w 1.4σ, tau_mech 2.4σ off nominal)
    for name in ("Servomotor.Ki_w", "Servomotor.tau_mech"):
        r = rows[name]
        lo = r["identified"] - 3 * (r["identified"] - r["minus_1sigma"])
        hi = r["identified"] + 3 * (r["plus_1sigma"] - r["identified"])
        assert lo <= r["nominal"] <= hi, name
        assert r["identified"] == pytest.approx(r["nominal"], rel=2e-3), name
    held = next(v for v in rep["validation"].values() if v["role"] == "held-out")
    for ch, v in held["nrmse"].items():
        assert v["identified"] <= v["nominal"] * 1.05, ch
    assert held["nrmse"]["x"]["identified"] < 0.5 * held["nrmse"]["x"]["nominal"]
    # the outputs: parameters.yaml runs as the identified model; the extends model
    pars = load_parameters_file(out / "parameters.yaml")
    assert set(pars) == set(rows)
    assert pars["Servomotor.Kp_w"] == pytest.approx(kp["identified"], rel=1e-5)
    mo = Path(rep["outputs"]["model"]).read_text()
    assert "extends EHA.Servomotor(" in mo and "Kp_w = " in mo
    assert Path(rep["outputs"]["mos"]).is_file()
    assert all(Path(p).is_file() for p in rep["outputs"]["plots"])
    # the EHA sources are untouched by the command
    assert servomotor_mo.read_bytes() == source_before
    o = run_scenario(LOAD, parameters=pars, write_files=False, plots=False)
    assert o.complete


def test_the_extends_model_builds_and_runs_as_the_parameters_file(tmp_path, fmu_dir):
    """Read-back: the calibrated model written by identify (an ``extends`` model and its
    .mos, built by the project's builder) gives the same run as the parameters file."""
    from eha_cosim.fmubuild.mos import run_script
    from eha_cosim.identify.workflow import write_model, write_parameters
    from eha_cosim.runner import load_parameters_file, run_scenario

    values = {"Servomotor.Kp_w": 0.5, "Servomotor.tau_mech": 0.0045}
    model = write_model(tmp_path, "IdentifiedTest", values, "test")
    write_parameters(tmp_path / "parameters.yaml", values, ["test"])
    built = {Path(r.path).stem: Path(r.path) for r in run_script(Path(model["mos"]))}
    assert set(built) == {"Servomotor"} and built["Servomotor"].parent == tmp_path / "fmus"
    a = run_scenario(LOAD, fmu_overrides=built, write_files=False, plots=False)
    b = run_scenario(
        LOAD,
        parameters=load_parameters_file(tmp_path / "parameters.yaml"),
        write_files=False,
        plots=False,
    )
    c = run_scenario(LOAD, write_files=False, plots=False)
    x = "LoadBench.x_lvdt"
    assert np.max(np.abs(a.result.signals[x] - b.result.signals[x])) < 1e-9
    assert np.max(np.abs(a.result.signals[x] - c.result.signals[x])) > 1e-4  # not nominal
