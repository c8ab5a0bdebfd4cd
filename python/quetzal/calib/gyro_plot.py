"""The gyro calibration figure, after the paper's Fig. 10: readings and fit, then the corrected error.

Built without pyplot (no global figure state, no display needed); the caller saves it.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from quetzal.calib.gyro import GyroCalibration
from quetzal.calib.gyro_plateaus import AXES

__all__ = ["calibration_figure"]

_COLOURS = {"rest": "0.4", "x": "tab:red", "y": "tab:green", "z": "tab:blue", "mixed": "tab:purple"}


def calibration_figure(cal: GyroCalibration) -> Figure:
    """Top row, per axis: plateau means of that axis' reading against its reference rate (rest and
    turning plateaus), with the fitted line. Bottom row: corrected rate minus reference, deg/s, on
    that axis for every plateau used, against the plateau's rate about its turning axis and
    coloured by that axis (so off-axis points show the cross-axis error).

    Parameters
    ----------
    cal : GyroCalibration
        A calibration with its plateaus, residuals (deg/s) and fitted sensitivity and bias.

    Returns
    -------
    matplotlib.figure.Figure
        Two rows by three axes (x, y, z).
    """
    fig = Figure(figsize=(11.0, 6.0), layout="constrained")
    axes = fig.subplots(2, 3)
    ref = np.array([p.ref_dps for p in cal.plateaus]).reshape(-1, 3)
    raw = np.array([p.raw_mean for p in cal.plateaus]).reshape(-1, 3)
    sem = np.array([p.raw_sem for p in cal.plateaus]).reshape(-1, 3)
    kinds = np.array([p.kind for p in cal.plateaus])
    # Against the rate on the plateau's own turning axis, so cross-axis errors show against their cause.
    turning = ref[np.arange(len(ref)), np.argmax(np.abs(ref), axis=1)]
    for i, axis in enumerate(AXES):
        top, bottom = axes[0, i], axes[1, i]
        on = cal.used & np.isin(kinds, ("rest", axis))
        if axis in cal.axes and on.any():
            top.errorbar(ref[on, i], raw[on, i], yerr=sem[on, i], fmt="s", mfc="none", color="tab:red",
                         label="plateau mean")
            span = np.linspace(ref[on, i].min(), ref[on, i].max(), 2)
            m, b = cal.sensitivity[i, i], cal.bias[i]
            top.plot(span, m * span + b, color="k", lw=1.0, label=f"fit {m:.4g} x {b:+.4g}")
            top.legend(loc="best", fontsize="x-small")
        else:
            top.text(0.5, 0.5, "not calibrated", ha="center", va="center", transform=top.transAxes)
        top.set_title(f"{axis} axis")
        top.set_xlabel(f"reference rate {axis}, deg/s")
        for kind in _COLOURS:
            sel = cal.used & (kinds == kind) & np.isfinite(cal.residuals_dps[:, i])
            if sel.any():
                bottom.plot(turning[sel], cal.residuals_dps[sel, i], "o", mfc="none", color=_COLOURS[kind],
                            label="rest" if kind == "rest" else f"turning {kind}")
        if bottom.get_legend_handles_labels()[1]:
            bottom.legend(loc="best", fontsize="x-small")
        bottom.axhline(0.0, color="k", lw=0.8)
        bottom.set_xlabel("plateau rate on its turning axis, deg/s")
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel(f"reading, {cal.raw_unit}")
    axes[1, 0].set_ylabel("corrected - reference, deg/s")
    fig.suptitle(f"gyro calibration, {cal.model} model: residual rms {cal.residual_rms_dps:.3g} deg/s "
                 f"({cal.residual_rms_ppm_fs:.0f} ppm of {cal.full_scale_dps:.4g} deg/s)", fontsize="medium")
    return fig
