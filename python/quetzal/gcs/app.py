"""The terminal ground station (Textual): `quetzal gcs URL` with no action.

The UI thread never waits on the radio: commands and parameter traffic run in worker threads
and report back through ``call_from_thread``; telemetry lands in a :class:`VehicleState` that
a 5 Hz timer draws. MANUAL_CONTROL goes out at 10 Hz whenever a vehicle is known: it is the
pilot's command stream, which the vehicle, once armed, stops on after 0.5 s of silence
(FS_CMD_TIMEOUT), a faster stop than its 3 s ground-station failsafe (FS_LINK_TIMEOUT).
"""

from __future__ import annotations

import time
from pathlib import Path

from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.widgets import DataTable, Footer, Input, RichLog, Static

from quetzal.gcs import render
from quetzal.gcs.state import VehicleState
from quetzal.link import LinkError, commands
from quetzal.link.capacity import capacity_note, quetzal_stream_rates
from quetzal.link.params import ParamClient

__all__ = ["GroundStation"]

LOST_AFTER_S = 3.0                # three missed 1 Hz heartbeats: the link is shown as lost
CAPACITY_CHECK_AFTER_S = 3.0      # rates need a few seconds of traffic to mean anything


class ParamInput(Input):
    """The NAME=VALUE box. It leaves the space bar alone: kill must work even while typing."""

    def check_consume_key(self, key: str, character: str | None) -> bool:
        return key != "space" and super().check_consume_key(key, character)


class GroundStation(App):
    TITLE = "Quetzal ground station"
    CSS = """
    #link { height: 1; background: $boost; }
    #top { height: 11; }
    #attitude, #motors { width: 1fr; border: round $secondary; }
    #horizon { width: 25; border: round $secondary; }
    #throttle, #battery, #param-status { height: 1; }
    #param-status.error { color: $error; }
    #bottom { height: 1fr; }
    #log { width: 1fr; border: round $secondary; }
    #params { width: 44; border: round $secondary; }
    """
    BINDINGS = [
        Binding("space", "kill", "KILL", priority=True),
        Binding("a", "arm", "arm"),
        Binding("d", "disarm", "disarm"),
        Binding("plus,equals_sign,up", "throttle_up", "throttle +"),
        Binding("minus,down", "throttle_down", "throttle -"),
        Binding("0", "throttle_zero", "throttle 0"),
        Binding("1", "motor_test(1)", "test M1", show=False),
        Binding("2", "motor_test(2)", "test M2", show=False),
        Binding("3", "motor_test(3)", "test M3", show=False),
        Binding("4", "motor_test(4)", "test M4", show=False),
        Binding("r", "record", "record tlog"),
        Binding("p", "fetch_params", "params"),
        Binding("e", "edit_param", "edit param"),
        Binding("escape", "leave_input", "leave input", show=False),
        Binding("q", "quit_gcs", "quit"),
    ]

    def __init__(self, link, *, throttle_step: float = 0.05, test_duty_pct: float = 6.0,
                 test_seconds: float = 2.0, tlog_dir: str | Path = ".", fetch_params: bool = True):
        super().__init__()
        self.link = link
        self.state = VehicleState()
        link.add_listener(self.state.on_message)
        self.throttle = commands.Throttle(throttle_step)
        self.params = ParamClient(link)
        self.test_throttle_pct = commands.duty_to_throttle_pct(test_duty_pct)
        self.test_duty_pct, self.test_seconds = test_duty_pct, test_seconds
        self.tlog_dir = Path(tlog_dir)
        self._auto_fetch = fetch_params
        self._started = time.monotonic()
        self._capacity_checked = link.serial_baud is None
        self._announced_vehicle = False

    def compose(self) -> ComposeResult:
        yield Static(id="link")
        with Horizontal(id="top"):
            yield Static(id="attitude")
            yield Static(id="horizon")
            yield Static(id="motors")
        yield Static(id="throttle")
        yield Static(id="battery")
        with Horizontal(id="bottom"):
            yield RichLog(id="log", wrap=True, markup=False)
            with Vertical(id="params"):
                yield DataTable(id="param-table", cursor_type="row")
                yield ParamInput(placeholder="NAME=VALUE, Enter to set", id="param-input")
                yield Static(id="param-status")
        yield Footer()

    def on_mount(self) -> None:
        self.query_one("#param-table", DataTable).add_columns("name", "value")
        self.log_line(f"listening on {self.link.url}" if self.link.url.kind == "udp" else f"opened {self.link.url}")
        self.set_interval(0.2, self.refresh_view)
        self.set_interval(0.1, self.send_manual)
        self.refresh_view()

    # ---- periodic work
    def send_manual(self) -> None:
        if self.link.vehicle is not None:
            try:
                commands.manual_control(self.link, self.throttle.value)
            except (LinkError, OSError):
                pass

    def refresh_view(self) -> None:
        quality = self.link.quality()
        recording = str(getattr(self.link, "tlog_path", "")) if self.link.recording else None
        self.query_one("#link", Static).update(render.link_line(
            str(self.link.url), self.link.vehicle, self.state.armed, quality, LOST_AFTER_S, recording))
        deg = self.state.finite_attitude_deg()
        self.query_one("#attitude", Static).update("\n".join(render.attitude_lines(deg)))
        a = self.state.attitude()
        self.query_one("#horizon", Static).update(
            "\n".join(render.horizon(a.roll, a.pitch)) if deg is not None else "no attitude")
        self.query_one("#motors", Static).update("\n".join(render.pulse_bars(self.state.motor_pulses_us())))
        t = self.throttle
        self.query_one("#throttle", Static).update(
            f"throttle {100 * t.value:3.0f} % {render.bar(t.value, 20)}  (+/- by {100 * t.step:g} %, 0: zero; "
            f"1-4: test a motor at {self.test_duty_pct:g} % duty for {self.test_seconds:g} s)")
        self.query_one("#battery", Static).update(render.battery_line(self.state.battery()))
        for line in self.state.new_texts():
            self.log_line(line)
        if self.link.vehicle is not None and not self._announced_vehicle:
            self._announced_vehicle = True
            self.log_line(f"vehicle {self.link.vehicle[0]}/{self.link.vehicle[1]} heard")
            if self._auto_fetch:
                self.action_fetch_params()
        if not self._capacity_checked and time.monotonic() - self._started > CAPACITY_CHECK_AFTER_S:
            self._capacity_checked = True
            self.check_capacity(quality)

    def check_capacity(self, quality) -> None:
        """On a serial link, warns when the telemetry received needs more than the link carries."""
        rates = {k: v for k, v in quality.rates_hz.items() if k != "PARAM_VALUE"}
        line = capacity_note(rates, self.link.serial_baud, quiet=True)
        if line:
            self.log_line(line)

    def log_line(self, text: str) -> None:
        self.query_one("#log", RichLog).write(time.strftime("%H:%M:%S ") + text)

    def _from_worker(self, fn, *args) -> None:
        try:
            self.call_from_thread(fn, *args)
        except RuntimeError:
            pass  # the app has closed meanwhile

    # ---- commands (each in a worker thread; the result comes back to the log)
    def _command(self, label: str, fn, *args) -> None:
        def work():
            try:
                ack = fn(self.link, *args)
                text = f"{label}: {ack.result_name}"
            except LinkError as exc:
                text = f"{label} failed: {exc}"
            self._from_worker(self.log_line, text)

        self.log_line(f"{label} ...")
        self.run_worker(work, thread=True, group="commands")

    def action_kill(self) -> None:
        self.throttle.zero()
        self.send_manual()
        self._command("KILL", commands.kill)

    def action_arm(self) -> None:
        self.throttle.zero()
        self._command("arm", commands.arm)

    def action_disarm(self) -> None:
        self.throttle.zero()
        self._command("disarm", commands.disarm)

    def action_throttle_up(self) -> None:
        self.throttle.up()
        self.send_manual()

    def action_throttle_down(self) -> None:
        self.throttle.down()
        self.send_manual()

    def action_throttle_zero(self) -> None:
        self.throttle.zero()
        self.send_manual()

    def action_motor_test(self, motor: int) -> None:
        self._command(f"motor test M{motor} at {self.test_duty_pct:g} % duty ({self.test_throttle_pct:.0f} % "
                      f"throttle) for {self.test_seconds:g} s", commands.motor_test, motor,
                      self.test_throttle_pct, self.test_seconds)

    def action_record(self) -> None:
        if self.link.recording:
            self.link.stop_tlog()
            self.log_line(f"stopped recording {self.link.tlog_path}")
            return
        path = self.tlog_dir / time.strftime("quetzal-%Y%m%d-%H%M%S.tlog")
        try:
            self.link.start_tlog(path)
            self.log_line(f"recording to {path}")
        except LinkError as exc:
            self.log_line(f"cannot record: {exc}")

    def action_quit_gcs(self) -> None:
        self.throttle.zero()
        self.send_manual()
        self.exit(0)

    # ---- parameters
    def action_fetch_params(self) -> None:
        if self.link.vehicle is None:
            self.log_line("no vehicle yet: parameters are fetched once its heartbeat arrives")
            return

        def work():
            try:
                params = self.params.fetch_all()
            except LinkError as exc:
                self._from_worker(self.log_line, f"parameter fetch failed: {exc}")
                return
            self._from_worker(self._show_params, params)

        self.run_worker(work, thread=True, group="params", exclusive=True)

    def _show_params(self, params: dict) -> None:
        table = self.query_one("#param-table", DataTable)
        table.clear()
        for name in sorted(params):
            table.add_row(name, params[name].text(), key=name)
        self.log_line(f"{len(params)} parameters")
        if self.link.serial_baud:
            self.check_configured_capacity(params)

    def check_configured_capacity(self, params: dict) -> None:
        """A Quetzal vehicle's SR_* parameters are its configured rates: a better estimate than the
        rates received, which a saturated link caps."""
        from quetzal.link.param_file import firmware_table

        try:
            rates = quetzal_stream_rates({n: p.value for n, p in params.items()}, firmware_table())
        except (LinkError, ImportError, AttributeError):
            return
        if rates:
            self._capacity_checked = True
            self.log_line(capacity_note(rates, self.link.serial_baud))

    def action_edit_param(self) -> None:
        self.query_one("#param-input", Input).focus()

    def action_leave_input(self) -> None:
        self.set_focus(None)

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        box = self.query_one("#param-input", Input)
        box.value = f"{event.row_key.value}="
        box.focus()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        name, sep, text = event.value.partition("=")
        name = name.strip()
        try:
            value = float(text)
        except ValueError:
            value = None
        if not sep or not name or value is None:
            self._param_status(f"type NAME=VALUE, e.g. FS_TIMEOUT=0.5 (got {event.value!r})", error=True)
            return

        def work():
            try:
                p = self.params.set(name, value)
            except LinkError as exc:
                self._from_worker(self._param_status, str(exc), True)
                return
            self._from_worker(self._param_set, p)

        self.run_worker(work, thread=True, group="params")

    def _param_set(self, p) -> None:
        table = self.query_one("#param-table", DataTable)
        if p.name in {k.value for k in table.rows}:
            table.update_cell(p.name, table.ordered_columns[1].key, p.text())
        else:
            table.add_row(p.name, p.text(), key=p.name)
        self._param_status(f"{p.name} = {p.text()}", error=False)
        self.query_one("#param-input", Input).value = ""

    def _param_status(self, text: str, error: bool) -> None:
        status = self.query_one("#param-status", Static)
        status.update(text)
        status.set_class(error, "error")
        self.log_line(("parameter error: " if error else "parameter set: ") + text)
