"""The diagnosis's search helpers on an analytic cost whose minima are known: the fit of
an effect's magnitude from the calibration (a cost multimodal along the magnitude, as
a delay makes it), and the multi-start LM's count of LM fits.  Role: read-back of the
search's design (docs/diagnose.md, "The decoupled halves"), no simulation involved."""

from __future__ import annotations

import numpy as np

from eha_cosim.diagnose.workflow import Settings, _effect_spread_lm, _multistart_lm

# u = [magnitude m, calibrated parameter a] in [0, 1]²: a ripple along m (local minima
# near m = 0.2, 0.4, 0.6; cost ~ 5-40) on a bowl whose global minimum is near m = 0.83
M_TRUE, A_TRUE = 0.83, 0.3


def _residual(u):
    m, a = u
    return np.array([10 * (m - M_TRUE), np.sqrt(30) * np.sin(5 * np.pi * m), 10 * (a - A_TRUE)])


def _counting_runner():
    calls = []

    def run_many(us):
        calls.extend(us)
        return [(_residual(np.asarray(u, float)), {}) for u in us]

    return run_many, calls


def _cost(res):
    return float(res.r @ res.r)


def test_a_local_fit_from_the_calibration_stops_in_a_ripple_the_spread_leaves():
    from eha_cosim.diagnose.calibrate import lm_fit

    run_many, _ = _counting_runner()
    u0 = np.array([0.15, 0.5])  # the magnitude's start the screening gave, say
    prior, w = np.zeros(2), np.zeros(2)  # no prior: the data decide
    local = lm_fit(run_many, u0, prior, w, iterations=8)
    assert _cost(local) > 10, "the analytic cost must trap a local fit (else the test is void)"
    best = _effect_spread_lm(run_many, u0, prior, w, [0], Settings())
    assert _cost(best) < 1.0
    assert abs(best.u[0] - M_TRUE) < 0.05 and abs(best.u[1] - A_TRUE) < 0.01


def test_the_spread_runs_one_lm_per_start_and_counts_all_their_simulations():
    run_many, calls = _counting_runner()
    st = Settings(decoupled_effect_starts=4, decoupled_iterations=2)
    res = _effect_spread_lm(run_many, np.array([0.15, 0.5]), np.zeros(2), np.zeros(2), [0], st)
    assert res.runs == len(calls)
    # each LM: its start, then per iteration 2 derivative runs and 2 trial steps at most
    assert 5 <= len(calls) <= 5 * (1 + 2 * (2 + 2))
    starts = [tuple(np.round(u, 6)) for u in calls]
    for g in (0.125, 0.375, 0.625, 0.875):  # the centred grid over the magnitude's range
        assert (g, 0.5) in starts


def test_the_multistart_runs_as_many_lm_fits_as_asked(monkeypatch):
    """``lm_starts`` LM fits (the hypercube keeps enough of its best for them); before
    this, only two of the hypercube's points were kept, so any ``lm_starts`` above 3
    ran 3 fits."""
    import eha_cosim.diagnose.workflow as wf

    n_lm = []
    real = wf.lm_fit

    def counted(*a, **k):
        n_lm.append(1)
        return real(*a, **k)

    monkeypatch.setattr(wf, "lm_fit", counted)
    run_many, _ = _counting_runner()
    args = (run_many, np.array([0.5, 0.5]), np.zeros(2), np.zeros(2))
    _multistart_lm(*args, iterations=1, scan=True, n_starts=16, lm_starts=6)
    assert len(n_lm) == 6
