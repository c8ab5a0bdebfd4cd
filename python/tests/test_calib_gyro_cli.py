"""`quetzal calibrate gyro`: the JSON document, the simulator log, --force, and one-line errors with exit
code 2 for bad CSVs and bad arguments."""

import datetime
import json

import numpy as np
import pytest
from calib_gyro_helpers import AXES, B_TRUE, FULL_RATES, S_TRUE, full_records, sim_record, table_record, table_scenario

from quetzal import sim
from quetzal.calib import GyroRecord
from quetzal.cli import main as quetzal_main


def main(argv):
    """`quetzal calibrate gyro ARGV`, in-process."""
    return quetzal_main(["calibrate", "gyro", *argv])


def write_csv(path, rec: GyroRecord, extra=None):
    cols = {"t": rec.t, **{f"ref_{a}": rec.ref_dps[:, i] for i, a in enumerate(AXES)},
            **{f"raw_{a}": rec.raw[:, i] for i, a in enumerate(AXES)}}
    if rec.temp_c is not None:
        cols["temp_c"] = rec.temp_c
    if rec.force_mps2 is not None:
        cols.update({f"acc_{a}": rec.force_mps2[:, i] for i, a in enumerate(AXES)})
    cols.update(extra or {})
    np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="",
               fmt="%.10g")
    return path


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_writes_the_json_document_with_every_field(tmp_path, capsys, rng):
    paths = [write_csv(tmp_path / f"{r.source}.csv", r) for r in full_records(rng)]
    out = tmp_path / "gyro.json"
    code, text, err = run_cli(capsys, *paths, "--out", out, "--sensor-id", "imu-7", "--plot", tmp_path / "g.png")
    assert code == 0, err
    assert "residual rms" in text and f"wrote {out}" in text
    doc = json.loads(out.read_text())
    for key in ("model", "raw_unit", "bias", "bias_se", "matrix", "matrix_se", "sensitivity", "sensitivity_se",
                "residual_rms_dps", "residual_rms_ppm_fs", "plateaus", "sensor_id", "date", "sample_rate_hz",
                "format_version", "g_sensitivity", "temperature", "notes", "sources"):
        assert key in doc, key
    assert doc["format_version"] == 1 and doc["model"] == "full" and doc["raw_unit"] == "deg/s"
    assert doc["sensor_id"] == "imu-7" and doc["date"] == datetime.date.today().isoformat()
    assert doc["sample_rate_hz"] == pytest.approx(20.0)
    assert len(doc["plateaus"]) == 18 and {"ref_dps", "raw_mean", "raw_sem", "kind", "used"} <= set(doc["plateaus"][0])
    # The firmware's convention: omega = matrix @ (raw - bias).
    p = doc["plateaus"][3]
    omega = np.array(doc["matrix"]) @ (np.array(p["raw_mean"]) - doc["bias"])
    assert np.degrees(omega) == pytest.approx(p["ref_dps"], abs=0.2)
    assert (tmp_path / "g.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_json_to_stdout_and_the_paper_model_on_a_simulator_log(tmp_path, capsys):
    _, path = sim_record(tmp_path, table_scenario())
    code, text, err = run_cli(capsys, path, "--model", "paper", "--json")
    assert code == 0, err
    doc = json.loads(text)
    assert doc["raw_unit"] == "counts" and doc["calibrated_axes"] == "x" and doc["paper_fit"][0]["axis"] == "x"
    assert doc["matrix"][1][1] is None  # NaN: y never turned


def test_cli_never_overwrites_without_force(tmp_path, capsys, rng):
    paths = [write_csv(tmp_path / f"{r.source}.csv", r) for r in full_records(rng)]
    out = tmp_path / "gyro.json"
    out.write_text("keep me")
    code, _, err = run_cli(capsys, *paths, "--out", out)
    assert code == 2 and "exists" in err and "--force" in err and out.read_text() == "keep me"
    code, _, err = run_cli(capsys, *paths, "--out", out, "--force")
    assert code == 0 and json.loads(out.read_text())["format_version"] == 1


def bad_csv(tmp_path, rng, name, mutate):
    rec = table_record(rng, FULL_RATES, "x", S_TRUE, B_TRUE)
    path = write_csv(tmp_path / f"{name}.csv", rec)
    lines = path.read_text().splitlines()
    path.write_text("\n".join(mutate(lines)) + "\n")
    return path


def _set_cell(lines, row, col, value):
    cells = lines[row].split(",")
    cells[lines[0].split(",").index(col)] = value
    return lines[:row] + [",".join(cells)] + lines[row + 1:]


def _set_column(lines, col, change):
    for row in range(1, len(lines)):
        lines = _set_cell(lines, row, col, change(lines[row].split(",")[lines[0].split(",").index(col)]))
    return lines


BAD_CSV = {
    "missing": (lambda ls: [ls[0].replace("raw_y", "raw_q")] + ls[1:], "missing column(s) raw_y"),
    "nan": (lambda ls: _set_cell(ls, 40, "raw_z", "nan"), "line 41, column raw_z: nan"),
    "text": (lambda ls: _set_cell(ls, 12, "ref_y", "fast"), "line 13, column ref_y: 'fast' is not a number"),
    "empty-cell": (lambda ls: _set_cell(ls, 9, "t", ""), "line 10, column t: empty"),
    "time": (lambda ls: ls[:30] + [ls[31], ls[30]] + ls[32:], "time is not increasing at line 32"),
    "fields": (lambda ls: ls[:5] + [ls[5] + ",1"] + ls[6:], "line 6 has 8 fields"),
    "header-only": (lambda ls: ls[:1], "0 data row(s)"),
    "still": (lambda ls: _set_column(ls, "ref_x", lambda v: "0"), "the reference never moves"),
    "short": (lambda ls: ls[:25], "too few plateaus: none found"),
    "two-plateaus": (lambda ls: ls[:241], "too few plateaus for the x axis: 2"),
    "ramp": (lambda ls: ls[:1] + [f"{k / 20},{max(0, k / 20 - 3)},0,0,0.1,0.2,0.3" for k in range(400)],
             "the reference moves but never holds a rate"),  # 3 s at rest, then a steady ramp
    "mixed": (lambda ls: _set_column(ls, "raw_x", lambda v: str(round(float(v)))),
              "mixed units: raw_x holds whole numbers"),
}


@pytest.mark.parametrize("name", sorted(BAD_CSV))
def test_cli_bad_csv_gives_one_line_and_exit_2(tmp_path, capsys, rng, name):
    mutate, message = BAD_CSV[name]
    path = bad_csv(tmp_path, rng, name, mutate)
    code, out, err = run_cli(capsys, path, "--model", "paper")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("quetzal calibrate gyro: error: ") and message in err, err


def test_cli_other_bad_inputs_give_one_line_and_exit_2(tmp_path, capsys, rng):
    one_axis = write_csv(tmp_path / "x.csv", table_record(rng, FULL_RATES, "x", S_TRUE, B_TRUE))
    three = [write_csv(tmp_path / f"{r.source}.csv", r) for r in full_records(rng)]
    free = tmp_path / "free.npz"
    sim.run(sim.parse_scenario({"scenario": {"duration_s": 0.5}, "firmware": {"rate_hz": 50.0}}, "free")).save(free)
    rate_table = sim_record(tmp_path, table_scenario())[1]
    (tmp_path / "junk.npz").write_bytes(b"PK\x03\x04 not really a zip")
    cases = [
        ([tmp_path / "absent.csv"], "cannot read it"),
        ([one_axis], "needs turning about all three axes; the data turns about x only"),
        ([free], "'free' mount has no reference rate"),
        ([tmp_path / "junk.npz"], "not a quetzal sim log"),
        ([rate_table, one_axis], "mixed units: the logs' readings are in counts and deg/s"),
        ([rate_table, "--raw-unit", "deg/s"], "mixed units"),
        ([one_axis, "--tolerance", "-1"], "argument --tolerance"),
        ([one_axis, "--model", "best"], "argument --model"),
        ([one_axis, "--min-plateau", "1", "--settle", "0.5"], "must exceed twice the settling margin"),
        ([*three, "--temp-degree", "2"], "needs a temp_c column"),
        ([*three, "--g-sensitivity", "on"], "cannot fit the g-sensitivity: the log has no specific force"),
        ([one_axis, "--out", tmp_path / "no" / "such" / "dir.json"], "its folder does not exist"),
    ]
    for argv, message in cases:
        code, out, err = run_cli(capsys, *argv)
        assert code == 2 and out == "", argv
        assert err.count("\n") == 1 and message in err and "Traceback" not in err, (argv, err)


def test_cli_drift_off_is_the_constant_bias_fit(tmp_path):
    """`--drift off` reaches the fit: its JSON records the setting, and a bad value is a usage error."""
    import json as _json

    from quetzal.cli import main

    log = tmp_path / "table.csv"
    t = np.arange(0.0, 60.0, 0.01)
    ref = np.where(t < 15, 0.0, np.where(t < 30, 20.0, np.where(t < 45, 50.0, 100.0)))
    rng = np.random.default_rng(3)
    raw = 0.64 * ref + 0.273 + rng.normal(0.0, 0.05, t.size)
    rows = ["t,ref_x,ref_y,ref_z,raw_x,raw_y,raw_z"]
    rows += [f"{a:.3f},{r:.1f},0,0,{x:.5f},0.1,-0.2" for a, r, x in zip(t, ref, raw)]
    log.write_text("\n".join(rows) + "\n")
    out = tmp_path / "cal.json"
    assert main(["calibrate", "gyro", str(log), "--model", "paper", "--drift", "off", "--out", str(out)]) == 0
    assert _json.loads(out.read_text())["settings"]["drift"] == "off"
    assert main(["calibrate", "gyro", str(log), "--drift", "sideways"]) == 2
