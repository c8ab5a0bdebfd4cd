"""The Textual ground station, headless, through Textual's test pilot against the fake vehicle."""

import asyncio
import time

from fake_vehicle import KILL, VehicleLink, ml
from textual.widgets import DataTable

from quetzal.gcs.app import GroundStation


async def until(pilot, predicate, timeout=3.0) -> bool:
    """Lets the app run until ``predicate`` holds (the vehicle answers on its own thread)."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        await pilot.pause(0.02)
    return True


def run_ui(scenario, tmp_path=None, **vehicle_kw):
    with VehicleLink(**vehicle_kw) as (vehicle, link):
        link.wait_heartbeat(3.0)
        app = GroundStation(link, tlog_dir=tmp_path or ".")
        app.params.timeout = 0.2

        async def go():
            async with app.run_test(size=(130, 40)) as pilot:
                await scenario(pilot, app, vehicle, link)

        asyncio.run(go())


def test_space_kills_from_anywhere(tmp_path):
    async def scenario(pilot, app, vehicle, link):
        await pilot.press("a")
        assert await until(pilot, lambda: vehicle.armed)
        await pilot.press("e")                          # even while typing a parameter
        await pilot.press("space")
        assert await until(pilot, lambda: vehicle.killed)
        assert vehicle.commands[-1].command == ml.MAV_CMD_COMPONENT_ARM_DISARM
        assert vehicle.commands[-1].param2 == KILL
        assert await until(pilot, lambda: "KILL: MAV_RESULT_ACCEPTED" in log_text(app))

    run_ui(scenario, tmp_path)


def log_text(app) -> str:
    return "\n".join(line.text for line in app.query_one("#log").lines)


def test_throttle_keys_step_manual_control_and_disarm_zeroes_it():
    async def scenario(pilot, app, vehicle, link):
        await pilot.press("a")
        assert await until(pilot, lambda: vehicle.armed)
        await pilot.press("plus", "plus", "equals_sign", "minus")
        assert await until(pilot, lambda: abs(vehicle.throttle - 0.10) < 1e-9)
        await pilot.press("d")
        assert await until(pilot, lambda: not vehicle.armed and vehicle.throttle == 0.0)

    run_ui(scenario)


def test_number_keys_test_that_motor():
    async def scenario(pilot, app, vehicle, link):
        await pilot.press("3")
        assert await until(pilot, lambda: vehicle.motor_test is not None)
        # 6 % duty on the nominal 5-10 % range is 20 % throttle, for the default 2 s.
        assert vehicle.motor_test == (3, 20.0, 2.0)

    run_ui(scenario)


def test_telemetry_is_shown():
    async def scenario(pilot, app, vehicle, link):
        assert await until(pilot, lambda: "pitch" in str(app.query_one("#attitude").render()))
        await pilot.pause(0.3)
        attitude = str(app.query_one("#attitude").render())
        assert "roll     +5.7 deg" in attitude and "pitch   -11.5 deg" in attitude   # 0.1, -0.2 rad
        assert "M1 1000 us" in str(app.query_one("#motors").render())
        assert "11.10 V" in str(app.query_one("#battery").render())                  # 3 x 3.7 V cells
        assert "vehicle 1/1 disarmed" in str(app.query_one("#link").render())

    run_ui(scenario)


def test_parameters_are_listed_and_a_rejection_is_shown():
    async def scenario(pilot, app, vehicle, link):
        table = app.query_one("#param-table", DataTable)
        assert await until(pilot, lambda: table.row_count == len(vehicle.params))
        await pilot.press("e", *"FS_TIMEOUT=7", "enter")
        status = app.query_one("#param-status")
        assert await until(pilot, lambda: "rejected" in str(status.render()))
        assert str(status.render()) == "FS_TIMEOUT: the vehicle rejected 7 and kept 0.5"
        assert status.has_class("error")
        app.query_one("#param-input").value = ""        # the refused text stays for correcting
        await pilot.press(*"FS_TIMEOUT=2", "enter")
        assert await until(pilot, lambda: vehicle.params["FS_TIMEOUT"][0] == 2.0)
        assert await until(pilot, lambda: table.get_cell("FS_TIMEOUT", table.ordered_columns[1].key) == "2")

    run_ui(scenario)


def test_r_records_a_tlog(tmp_path):
    async def scenario(pilot, app, vehicle, link):
        await pilot.press("r")
        assert link.recording
        await pilot.pause(0.3)
        await pilot.press("r")
        assert not link.recording

    run_ui(scenario, tmp_path)
    files = list(tmp_path.glob("quetzal-*.tlog"))
    assert len(files) == 1 and files[0].stat().st_size > 0
