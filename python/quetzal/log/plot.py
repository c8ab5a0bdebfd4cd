"""Figures of a tlog: attitude, ESC outputs, battery, link events. Each returns a Figure (Agg)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
from matplotlib.figure import Figure  # noqa: E402

from quetzal.log.tlog import TlogData  # noqa: E402

__all__ = ["attitude_figure", "esc_figure", "battery_figure", "link_figure", "FIGURES"]

_COLOURS = {"arm": "tab:red", "disarm": "tab:green", "link": "tab:orange", "text": "tab:gray"}


def _empty(ax, what: str) -> None:
    ax.text(0.5, 0.5, f"no {what} in this log", ha="center", va="center", transform=ax.transAxes)


def _marks(ax, data: TlogData) -> None:
    """Arming, disarming and link drops as vertical lines, so every plot shows them."""
    for t, kind, _ in data.events:
        if kind in ("arm", "disarm", "link"):
            ax.axvline(t, color=_COLOURS[kind], lw=0.8, ls="--")


def _figure(data: TlogData, title: str):
    fig = Figure(figsize=(9, 4.5), layout="constrained")
    ax = fig.add_subplot()
    ax.set_title(f"{title} - {data.path}", fontsize=10)
    ax.set_xlabel("time from the first packet, s")
    ax.grid(alpha=0.3)
    return fig, ax


def attitude_figure(data: TlogData) -> Figure:
    fig, ax = _figure(data, "Attitude (ATTITUDE)")
    if len(data.attitude_t) == 0:
        _empty(ax, "ATTITUDE")
    for i, name in enumerate(("roll", "pitch", "yaw")):
        if len(data.attitude_t):
            ax.plot(data.attitude_t, data.attitude_deg[:, i], label=name)
    ax.set_ylabel("deg")
    _marks(ax, data)
    if len(data.attitude_t):
        ax.legend(loc="upper right")
    return fig


def esc_figure(data: TlogData) -> Figure:
    fig, ax = _figure(data, "ESC outputs (SERVO_OUTPUT_RAW)")
    if len(data.esc_t) == 0:
        _empty(ax, "SERVO_OUTPUT_RAW")
    else:
        for i in range(data.esc_us.shape[1]):
            ax.plot(data.esc_t, data.esc_us[:, i], label=f"motor {i + 1}", drawstyle="steps-post")
        ax.legend(loc="upper right")
    ax.set_ylabel("pulse, us")
    _marks(ax, data)
    return fig


def battery_figure(data: TlogData) -> Figure:
    fig, ax = _figure(data, "Battery (BATTERY_STATUS)")
    if len(data.battery_t) == 0:
        _empty(ax, "BATTERY_STATUS")
    else:
        ax.plot(data.battery_t, data.battery_v, color="tab:blue", label="voltage")
        ax2 = ax.twinx()
        ax2.plot(data.battery_t, data.battery_a, color="tab:red", label="current")
        ax2.set_ylabel("current, A", color="tab:red")
    ax.set_ylabel("voltage, V", color="tab:blue")
    _marks(ax, data)
    return fig


def link_figure(data: TlogData) -> Figure:
    fig, ax = _figure(data, "Link: lost packets and events")
    if len(data.loss_t):
        ax.vlines(data.loss_t, 0, data.loss_n, color="tab:orange", label="packets lost")
    ax.set_ylabel("packets lost at once")
    ax.set_ylim(bottom=0, top=max(2.0, float(data.loss_n.max()) + 1 if len(data.loss_n) else 2.0))
    ax.set_xlim(-0.02 * max(data.duration_s, 1.0), max(data.duration_s, 1.0) * 1.02)
    last_t, slot = None, 0
    for t, kind, text in data.events:
        ax.axvline(t, color=_COLOURS[kind], lw=0.8, ls="--")
        # Events close together (arming and its status text) get their labels staggered.
        slot = (slot + 1) % 3 if last_t is not None and t - last_t < 0.03 * max(data.duration_s, 1.0) else 0
        last_t = t
        ax.text(t, 0.98 - 0.33 * slot, f" {text}", rotation=90, va="top", fontsize=7, color=_COLOURS[kind],
                transform=ax.get_xaxis_transform())
    total = int(data.loss_n.sum()) if len(data.loss_n) else 0
    ax.text(0.01, 0.02, f"{data.messages} packets, {total} lost by sequence number, {data.bad_packets} bad",
            transform=ax.transAxes, fontsize=8)
    return fig


FIGURES = {"attitude.png": attitude_figure, "esc.png": esc_figure, "battery.png": battery_figure,
           "link.png": link_figure}
