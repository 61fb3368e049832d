"""Structural detectability and isolability of the EHA's equations
(faultdiagnosistoolbox, Frisk, Krysander, Jung; MIT).

The incidence below is this project's own: the equations of the closed-loop EHA as the
Modelica sources write them (thesis Eq. 3.3-3.16, §3.6), first order, each derivative an
unknown of its own tied by a differential constraint.  Every catalogue effect and every
uncertain parameter is a *fault* here: it enters one equation of its own
``theta_k = nominal + f_k`` and ``theta_k`` enters the physics equations it acts in.
Known signals: the commands (x_ref, T_ext) and the measured channels.

Structural analysis ignores excitation, magnitude and the parameters' ranges: what it
calls isolable is an upper bound.  The report states the data-based isolability
(:mod:`.isolability`) as what the recording can tell apart, and this matrix beside it.
"""

from __future__ import annotations

__all__ = ["STRUCTURAL_FAULTS", "structural_isolability"]

#: fault -> the unknown it defines (theta) and the physics equations that unknown is in
STRUCTURAL_FAULTS: dict[str, tuple[str, ...]] = {
    # uncertain parameters
    "Servomotor.w_max": ("delay",),  # the analog command's speed scaling
    "Servomotor.J": ("motor",),
    "Servomotor.k_aw_w": ("speed_pi",),
    "Servomotor.k_aw_i": ("current_pi",),
    "Servomotor.Kp_w": ("speed_pi",),
    "Servomotor.Ki_w": ("speed_int",),
    "Servomotor.Kp_i": ("current_pi",),
    "Servomotor.Ki_i": ("current_int",),
    "Servomotor.k_emf": ("current_pi",),
    "Servomotor.tau_el": ("delay",),
    "Servomotor.tau_mech": ("delay",),
    "Servomotor.I_max": ("current_limit",),
    "Servomotor.K_vm": ("motor",),
    "Hydraulics.eta_mech": ("pump_torque",),
    "Hydraulics.eta_vol": ("pump_flow",),
    "Hydraulics.V_dead": ("chamber_a", "chamber_b"),
    "Hydraulics.beta": ("chamber_a", "chamber_b"),
    "Hydraulics.p_acc0": ("accumulator",),
    "LoadBench.M_piston": ("force",),
    "LoadBench.M_lever": ("force",),
    "LoadBench.K_vp": ("friction",),
    "LoadBench.F_bk": ("friction",),
    # catalogue effects
    "friction_asymmetric": ("friction",),
    "entrained_air": ("chamber_a", "chamber_b"),
    "pump_low_speed_leakage": ("pump_flow",),
    "cylinder_leakage": ("cross_leak",),
    "drive_delay": ("delay",),
    "structural_compliance": ("compliance",),
    "torque_limit": ("current_limit",),
    "accumulator_dynamics": ("accumulator",),
}

#: physics equations: name -> unknowns (known signals are prefixed "z:")
_EQUATIONS: dict[str, tuple[str, ...]] = {
    "controller": ("u", "x_load", "z:x_ref"),  # §3.6: u = Kp (x_ref - x)
    "delay": ("w_cmd", "u"),  # §4.1.3: both drive delays on the command
    "speed_int": ("ds_w", "w_cmd", "w"),  # speed-loop integrator input
    "speed_pi": ("i_ref0", "w_cmd", "w", "s_w"),  # speed PI
    "current_limit": ("i_ref", "i_ref0"),  # current limit I_max
    "current_int": ("ds_i", "i_ref", "i"),
    "current_pi": ("V", "i_ref", "i", "s_i", "w"),  # with the back-EMF feed-forward
    "winding": ("di", "V", "i", "w"),  # Eq. 3.13
    "motor": ("dw", "i", "T_p", "w"),  # Eq. 3.14, 3.15
    "pump_torque": ("T_p", "p_a", "p_b"),  # Eq. 3.16
    "pump_flow": ("Q_p", "w", "p_a", "p_b"),  # Eq. 3.3, 3.4, Table 7
    "cross_leak": ("Q_l", "p_a", "p_b"),  # K_ilc
    "accumulator": ("p_acc",),  # Eq. 3.8 / constant
    "check_a": ("Q_ca", "p_a", "p_acc"),  # Eq. 3.9-3.11
    "check_b": ("Q_cb", "p_b", "p_acc"),
    "chamber_a": ("dp_a", "p_a", "Q_p", "Q_l", "Q_ca", "v", "x_p"),  # Eq. 3.5
    "chamber_b": ("dp_b", "p_b", "Q_p", "Q_l", "Q_cb", "v", "x_p"),  # Eq. 3.6
    "friction": ("F_f", "v"),  # Eq. 3.7
    "force": ("dv", "p_a", "p_b", "F_f", "v", "z:T_ext"),  # Eq. 3.7 with the lever
    "position": ("dx", "v"),
    "compliance": ("x_load", "x_p"),  # rigid: x_load = x_p
    "sensor_x": ("x_load", "z:x"),
    "sensor_w": ("w", "z:w"),
    "sensor_pa": ("p_a", "z:p_a"),
    "sensor_pb": ("p_b", "z:p_b"),
    "sensor_pacc": ("p_acc", "z:p_acc"),
}
#: the channel each sensor equation measures
_SENSED = {
    "sensor_x": "x",
    "sensor_w": "w",
    "sensor_pa": "p_a",
    "sensor_pb": "p_b",
    "sensor_pacc": "p_acc",
}
#: derivative -> state (differential constraints)
_DIFF = {
    "di": "i",
    "dw": "w",
    "dp_a": "p_a",
    "dp_b": "p_b",
    "dv": "v",
    "dx": "x_p",
    "ds_w": "s_w",
    "ds_i": "s_i",
}


def _model(channels, faults):
    """(X, F, Z, x, f, z) incidence of the equations for the measured ``channels``."""
    eqs = {
        k: v
        for k, v in _EQUATIONS.items()
        if not (k.startswith("sensor_") and _SENSED[k] not in channels)
    }
    rows = []  # (unknowns, faults, knowns)
    thetas = {}
    for f in faults:
        th = "th_" + f.replace(".", "_")
        thetas[f] = th
        rows.append(({th}, {f}, set()))  # theta_k = nominal + f_k
    for name, vs in eqs.items():
        unk = {v for v in vs if not v.startswith("z:")}
        kn = {v[2:] for v in vs if v.startswith("z:")}
        unk |= {thetas[f] for f in faults if name in STRUCTURAL_FAULTS[f]}
        rows.append((unk, set(), kn))
    diff_rows = []
    for d, s in _DIFF.items():
        if s is not None:
            diff_rows.append(({d, s}, set(), set(), (d, s)))
    xs = sorted({v for r in rows for v in r[0]} | {v for r in diff_rows for v in r[0]})
    zs = sorted({v for r in rows for v in r[2]})
    X = []
    F = []
    Z = []
    for unk, fs, kn in rows:
        X.append([1 if v in unk else 0 for v in xs])
        F.append([1 if f in fs else 0 for f in faults])
        Z.append([1 if v in kn else 0 for v in zs])
    for _unk, _, _, (d, s) in diff_rows:
        # differential constraint: 3 marks the derivative, 2 the integrated state
        X.append([3 if v == d else 2 if v == s else 0 for v in xs])
        F.append([0] * len(faults))
        Z.append([0] * len(zs))
    return X, F, Z, xs, list(faults), zs


def structural_isolability(channels, faults=None) -> dict:
    """Structural detectability and single-fault isolability (mixed causality) of the
    effects and uncertain parameters with the measured ``channels``; ``available``
    False (and the reason) when faultdiagnosistoolbox is not installed."""
    faults = list(faults or STRUCTURAL_FAULTS)
    unknown = [f for f in faults if f not in STRUCTURAL_FAULTS]
    faults = [f for f in faults if f in STRUCTURAL_FAULTS]
    try:
        import faultdiagnosistoolbox as fdt
    except ImportError as e:
        return {"available": False, "reason": f"faultdiagnosistoolbox not importable: {e}"}
    X, F, Z, xs, fs, zs = _model(channels, faults)
    model = fdt.DiagnosisModel(
        {"type": "MatrixStruc", "X": X, "F": F, "Z": Z, "x": xs, "f": fs, "z": zs},
        name="EHA closed loop",
    )
    df, ndf = model.DetectabilityAnalysis()
    im = model.IsolabilityAnalysis()
    # im[i, j] = 1: fault i cannot be isolated from fault j (the MATLAB toolbox's
    # convention; the Python docstring says the opposite, the code computes this: a
    # fault that stays in a submodel decoupling j is *seen* by a test insensitive to j,
    # and that is what 0 marks)
    iso = [
        [not bool(im[i, j]) and i != j and fs[i] in df for j in range(len(fs))]
        for i in range(len(fs))
    ]
    not_from = {
        a: [b for j, b in enumerate(fs) if j != i and not iso[i][j]] for i, a in enumerate(fs)
    }
    return {
        "available": True,
        "method": "faultdiagnosistoolbox 0.12 structural analysis (Dulmage-Mendelsohn, "
        "mixed causality) of the equations in eha_cosim/diagnose/structural.py; "
        "an upper bound: it ignores excitation, magnitudes and ranges",
        "faults": fs,
        "detectable": df,
        "not_detectable": ndf,
        "isolable": iso,
        "not_isolable_from": not_from,
        "not_in_the_structural_model": unknown,
    }
