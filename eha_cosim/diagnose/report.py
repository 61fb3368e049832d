"""report.json, report.md and the PNG plots of a diagnosis."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..results import atomic_open, atomic_write_text
from .catalogue import EFFECTS

__all__ = ["write_report"]

_DISP = {
    "x": (1e3, "mm"),
    "w": (60 / (2 * np.pi), "rpm"),
    "p_a": (1e-5, "bar"),
    "p_b": (1e-5, "bar"),
    "p_acc": (1e-5, "bar"),
    "p_load": (1e-5, "bar"),
}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _json(obj):
    from ..results.files import json_safe

    return json_safe(obj)


def _plot_channels(path, t, meas, sims, labels, channels, title):
    plt = _plt()
    fig, axes = plt.subplots(len(channels), 2, figsize=(13, 2.6 * len(channels)), squeeze=False)
    for i, ch in enumerate(channels):
        k, u = _DISP.get(ch, (1.0, ""))
        ax, axr = axes[i]
        ax.plot(t, meas[ch] * k, color="0.6", lw=0.8, label="measured")
        for s, lab, col in zip(sims, labels, ("tab:blue", "tab:orange", "tab:green")):
            if s is not None and ch in s:
                ax.plot(t, s[ch] * k, lw=1.0, color=col, label=lab)
                axr.plot(t, (meas[ch] - s[ch]) * k, lw=0.6, color=col, label=lab)
        ax.set_ylabel(f"{ch} [{u}]")
        axr.set_ylabel(f"residual {ch} [{u}]")
        if i == 0:
            ax.legend(fontsize=7)
            axr.legend(fontsize=7)
            ax.set_title(title, fontsize=9)
    axes[-1][0].set_xlabel("time [s]")
    axes[-1][1].set_xlabel("time [s]")
    fig.tight_layout()
    with atomic_open(path, "wb") as fh:  # never a half-written plot
        fig.savefig(fh, format="png", dpi=90)
    plt.close(fig)


def _plot_regimes(path, gaps, labels, channels):
    plt = _plt()
    regs = None
    for g in gaps:
        for ch in channels:
            if g and ch in g and "by_regime" in g[ch]:
                regs = list(g[ch]["by_regime"])
                break
        if regs:
            break
    if not regs:
        return
    fig, axes = plt.subplots(1, len(channels), figsize=(4 * len(channels), 4), squeeze=False)
    for j, ch in enumerate(channels):
        ax = axes[0][j]
        k, u = _DISP.get(ch, (1.0, ""))
        w = 0.8 / len(gaps)
        for i, (g, lab) in enumerate(zip(gaps, labels)):
            if not g or ch not in g:
                continue
            vals = [g[ch]["by_regime"].get(r, {}).get("rms", 0) * k for r in regs]
            ax.barh(np.arange(len(regs)) + i * w, vals, height=w, label=lab)
        ax.axvline(gaps[0][ch]["noise_floor"] * k, color="k", ls="--", lw=0.8, label="noise floor")
        ax.set_yticks(np.arange(len(regs)) + 0.4 - w / 2)
        ax.set_yticklabels(regs if j == 0 else [""] * len(regs), fontsize=8)
        ax.set_title(f"rms residual {ch} [{u}]", fontsize=9)
        if j == 0:
            ax.legend(fontsize=7)
    fig.tight_layout()
    with atomic_open(path, "wb") as fh:  # never a half-written plot
        fig.savefig(fh, format="png", dpi=90)
    plt.close(fig)


def _fmt(v, unit=""):
    if v is None:
        return "—"
    return f"{v:.4g}{(' ' + unit) if unit else ''}"


def _gap_table(before, after, label_b="before", label_a="after"):
    rows = [
        "| channel | noise floor | rms "
        + label_b
        + " | rms "
        + label_a
        + " | excess "
        + label_b
        + " | excess "
        + label_a
        + " | lag "
        + label_b
        + " |",
        "|---|---|---|---|---|---|---|",
    ]
    for ch, g in before.items():
        k, u = _DISP.get(ch, (1.0, ""))
        a = (after or {}).get(ch, {})
        rows.append(
            f"| {ch} | {_fmt(g['noise_floor'] * k, u)} | {_fmt(g['rms'] * k, u)} | "
            f"{_fmt(a.get('rms', np.nan) * k, u)} | {_fmt(g['excess_rms'] * k, u)} | "
            f"{_fmt(a.get('excess_rms', np.nan) * k, u)} | {g['lag_s'] * 1e3:.2f} ms |"
        )
    return "\n".join(rows)


def write_report(
    out_dir, report, t, meas, nominal, calibrated, after, masks, floors, channels, held=()
):
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plots = []
    pchan = [c for c in channels]
    _plot_channels(
        out / "channels.png",
        t,
        meas,
        [nominal, calibrated, after],
        ["before (nominal)", "calibrated", "after (diagnosed model)"],
        pchan,
        f"{Path(report['fit_file']).name}: {report['verdict']}",
    )
    plots.append("channels.png")
    _plot_regimes(
        out / "residual_by_regime.png",
        [report["gap_before"], report["gap_calibrated"], report["gap_after"]],
        ["before", "calibrated", "after"],
        [c for c in pchan if c in report["gap_before"]],
    )
    plots.append("residual_by_regime.png")
    report["plots"] = plots
    atomic_write_text(out / "report.json", json.dumps(_json(report), indent=1))
    md = [
        f"# Diagnosis: {Path(report['scenario']).name}",
        "",
        f"**{report['verdict']}**",
        "",
        f"Fitted on `{report['fit_file']}`"
        + (
            "; held out: " + ", ".join(f"`{h['file']}`" for h in report["held_out"])
            if report["held_out"]
            else ""
        ),
        "",
        f"Residual energy per sample (1 = the noise floor): nominal "
        f"{report['rss_per_sample']['nominal']:.3g}, calibrated "
        f"{report['rss_per_sample']['calibrated']:.3g}, with the named effect "
        f"{_fmt(report['rss_per_sample']['chosen'])}; effective samples "
        f"{report['effective_samples']:.0f} of {report['samples']}.",
        "",
        "## Calibration (uncertain nominal parameters)",
        "",
        "| parameter | nominal | calibrated | ±1σ | on a bound |",
        "|---|---|---|---|---|",
    ]
    md[1:1] = [
        f"Verdict kind: `{report['verdict_kind']}`; missing_effect: `{report['missing_effect']}`.",
        "",
    ]
    for v, c in report["calibration"]["parameters"].items():
        md.append(
            f"| {v} | {_fmt(c['nominal'])} | {_fmt(c['value'])} | {_fmt(c['std'])} | "
            f"{c.get('on_bound') or ''} |"
        )
    md += [
        "",
        "## Candidates (effect + recalibration, ranked by BIC)",
        "",
        "| rank | effect | −ΔBIC | share of gap closed | per channel | survives "
        "recalibration (χ²) | named | fitted (±1σ) | strongest regimes |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for i, c in enumerate(report["candidates"] + report["pairs"], 1):
        fit = "; ".join(
            f"{k.split('.', 1)[1]} = {_fmt(v['value'])} ± {_fmt(v['std'])}"
            for k, v in c["fitted"].items()
        )
        per = ", ".join(f"{k} {v:.2f}" for k, v in c.get("closed_by_channel", {}).items())
        md.append(
            f"| {i} | {c['effect']} | {c['score']:.1f} | {c['closed_share_of_gap']:.2f} | "
            f"{per} | {'yes' if c.get('survives_recalibration') else 'no'} "
            f"({c.get('survival_chi2', 0):.1f}) | {'yes' if c.get('named') else 'no'} | "
            f"{fit} | {', '.join(c['evidence']['strongest_regimes'])} |"
        )
    iso = report.get("isolability")
    if iso:
        md += [
            "",
            "## Isolability on this experiment",
            "",
            iso["method"],
            "",
            "Not isolable from each other: "
            + (", ".join(" / ".join(g) for g in iso["non_isolable_effect_groups"]) or "none"),
            "",
            "Effects and the uncertain parameters they cannot be told apart from: "
            + (
                "; ".join(
                    f"{e}: {', '.join(v)}"
                    for e, v in iso["non_isolable_from_parameters"].items()
                    if v
                )
                or "none"
            ),
            "",
            "Share of each effect's signature left after recalibration: "
            + ", ".join(f"{e} {v:.2f}" for e, v in iso["effect_left_after_recalibration"].items()),
        ]
    sti = report.get("isolability_structural")
    if sti and sti.get("available"):
        md += [
            "",
            "Structural analysis (upper bound: " + sti["method"] + "): not isolable "
            "from each other: "
            + (
                "; ".join(
                    f"{f}: {', '.join(v)}"
                    for f, v in sti["not_isolable_from"].items()
                    if v and f in EFFECTS
                )
                or "none"
            ),
        ]
    elif sti:
        md += ["", f"Structural analysis not run: {sti['reason']}"]
    if report["skipped"]:
        md += ["", "Not tried: " + "; ".join(f"{k} ({v})" for k, v in report["skipped"].items())]
    md += [
        "",
        "## Gap per channel: before (nominal) → after (diagnosed model)",
        "",
        _gap_table(report["gap_before"], report["gap_after"]),
        "",
    ]
    md += ["## Where the gap lives (nominal model)", ""]
    for ch, g in report["gap_before"].items():
        regs = sorted(
            g.get("by_regime", {}).items(),
            key=lambda kv: -kv[1]["share_of_gap"] / max(kv[1]["time_share"], 1e-9),
        )[:3]
        bands = sorted(g["frequency_bands"].items(), key=lambda kv: -kv[1])[:2]
        win = g.get("worst_windows", [])[:1]
        md.append(
            f"- **{ch}**: "
            + ", ".join(
                f"{k} ({v['share_of_gap']:.0%} of the gap in {v['time_share']:.0%} of the time)"
                for k, v in regs
            )
            + "; bands "
            + ", ".join(f"{k} {v:.0%}" for k, v in bands)
            + (
                f"; worst window {win[0]['from']:.2f}-{win[0]['to']:.2f} s "
                f"({win[0]['share_of_excess']:.0%} of the excess)"
                if win
                else ""
            )
            + f"; lag {g['lag_s'] * 1e3:.2f} ms"
        )
    for h in report["held_out"]:
        md += [
            "",
            f"## Held-out `{h['file']}`",
            "",
            _gap_table(h["gap_before"], h["gap_after"]) if h["gap_before"] else "(did not run)",
        ]
    md += [
        "",
        "## Model",
        "",
        f"`{report['model']}` (built with `{report['model_build']['mos']}`)"
        if report["model"]
        else f"No model written ({report['verdict_kind']}).",
        "",
        "![channels](channels.png)",
        "",
        "![residual by regime](residual_by_regime.png)",
        "",
        f"Wall time {report['wall_time_s']:.0f} s.",
    ]
    atomic_write_text(out / "report.md", "\n".join(md) + "\n")
