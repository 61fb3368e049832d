"""``eha-cosim synth``: "measured" data from the model with one hidden effect.

The scenario is co-simulated with the effect switched on (its magnitude parameters
set; a structural effect runs its extended, rebuilt component FMU), sampled at 1 kHz,
sensor noise added as the thesis describes (:mod:`.noise`), and written in the
measured-data CSV format with nothing that names the effect (no comments).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..eha import CHANNELS
from ..errors import InputError
from .catalogue import EFFECTS
from .catalogue import effect as get_effect

__all__ = ["parse_effect_spec", "synthesize", "write_measured"]

#: written channels (what the bench records): inputs, LVDT, motor speed, the chamber
#: pressures and the accumulator outlet's
WRITE_CHANNELS = ("x_ref", "u_cmd", "T_ext", "x", "w", "p_a", "p_b", "p_acc")


def parse_effect_spec(text: str) -> tuple[str, dict[str, float]]:
    """``ID`` -> defaults; ``ID=MAG`` -> the effect's main magnitude; ``ID:p=v,q=w`` ->
    named parameters (``_`` prefix may be left out)."""
    from ..units import parse_quantity

    text = text.strip()
    if ":" in text:
        eid, rest = text.split(":", 1)
        e = get_effect(eid.strip())
        vals = dict(e.synth_default)
        for item in rest.split(","):
            if "=" not in item:
                raise InputError(f"--effect {text!r}: expected name=value in {item!r}")
            k, v = item.split("=", 1)
            k = k.strip()
            if not k.startswith(e.id):
                k = f"{e.id}_{k}"
            if k not in {p.name for p in e.params}:
                raise InputError(
                    f"--effect {text!r}: '{k}' is no magnitude parameter of "
                    f"{e.id} ({', '.join(p.name for p in e.params)})"
                )
            vals[k] = float(v) if _isnum(v) else float(parse_quantity(v.strip()))
        return e.id, vals
    if "=" in text:
        eid, mag = text.split("=", 1)
        e = get_effect(eid.strip())
        vals = dict(e.synth_default)
        try:
            vals[e.magnitude] = float(mag)
        except ValueError:
            raise InputError(f"--effect {text!r}: magnitude {mag!r} is not a number") from None
        return e.id, vals
    e = get_effect(text)
    return e.id, dict(e.synth_default)


def _isnum(v):
    try:
        float(v)
        return True
    except ValueError:
        return False


def synthesize(
    scenario_path,
    effects: dict[str, dict[str, float]] | None = None,
    *,
    noise: str | None = "thesis",
    seed: int = 0,
    parameters: dict | None = None,
    fs: float = 1000.0,
):
    """The "measured" Result (channels in SI) of ``scenario_path`` with ``effects``
    ``{id: {param: value}}`` on and ``parameters`` ``{"FMU.var": v}`` (a perturbed
    nominal plant) set."""
    import dataclasses

    from ..results.result import Result
    from ..runner import load_scenario, run_scenario
    from .models import catalogue_fmus
    from .noise import add_thesis_noise
    from .sim import SIM_VARIABLE

    sc = load_scenario(scenario_path)
    sc = dataclasses.replace(sc, checks=[])
    params = dict(parameters or {})
    fmus = {}
    structural = [e for e in (effects or {}) if EFFECTS[e].switch]
    cat = catalogue_fmus() if structural else {}
    hosts = {}
    for eid, vals in (effects or {}).items():
        e = EFFECTS[eid]
        if e.switch:
            if e.host in hosts:
                raise InputError(f"two structural effects in {e.host}: not supported")
            hosts[e.host] = eid
            fmus[e.host] = cat[eid]
        for k, v in vals.items():
            params[f"{e.host}.{k}"] = v
    out = run_scenario(sc, parameters=params, fmu_overrides=fmus, write_files=False, plots=False)
    if not out.complete:
        raise InputError(
            f"the synthesis run did not complete ({out.status}): {out.summary.get('message')}"
        )
    res = out.result
    t = (
        np.arange(int(np.floor((sc.stop_time - sc.start_time) * fs + 1e-9)) + 1) / fs
        + sc.start_time
    )
    sig = {}
    for ch in WRITE_CHANNELS:
        var = SIM_VARIABLE[ch]
        if var in res.signals:
            if ch in ("x_ref", "u_cmd", "T_ext"):
                # commands: the value held at each sample instant (no interpolation
                # across a step), what a data logger writes
                idx = np.searchsorted(res.time, t + 1e-9, side="right") - 1
                sig[ch] = res.signals[var][np.clip(idx, 0, res.time.size - 1)]
            else:
                sig[ch] = np.interp(t, res.time, res.signals[var])
    rng = np.random.default_rng(seed)
    if noise == "thesis":
        sig = add_thesis_noise(t, sig, rng)
    elif noise not in (None, "none"):
        raise InputError(f"--noise {noise!r}: expected 'thesis' or 'none'")
    units = {ch: res.units.get(SIM_VARIABLE[ch], "") for ch in sig}
    return Result(t, sig, units, {}, CHANNELS)


def write_measured(path, result) -> None:
    from ..results.csvio import write_csv

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_csv(path, result, precision=9)
