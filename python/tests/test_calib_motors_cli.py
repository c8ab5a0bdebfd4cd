"""`quetzal calibrate motors`: JSON, plots and --force, Vrms rows, register(), and one-line errors with
exit code 2 for bad bench files and bad arguments."""

import argparse
import json

import pytest
from calib_motors_helpers import KF, PNG_MAGIC, RPM, step_log, table2_like, write_csv

from quetzal.cli import main as quetzal_main
from quetzal.cli.calibrate_motors import register


def main(argv):
    """`quetzal calibrate motors ARGV`, in-process."""
    return quetzal_main(["calibrate", "motors", *argv])


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def bench_csv(path, with_thrust=True):
    rows = []
    for s in table2_like():
        for d, r in zip(s.duty_pct, s.rpm):
            rows.append([s.motor, d, f"{r:.3f}"] + ([f"{KF * (r / RPM * 4.5) ** 2:.5f}"] if with_thrust else []))
    return write_csv(path, ["motor", "duty_pct", "rpm"] + (["thrust_n"] if with_thrust else []), rows)


def test_cli_json_out_and_plot_and_force(tmp_path, capsys):
    csv_path, out, png = bench_csv(tmp_path / "bench.csv"), tmp_path / "motors.json", tmp_path / "motors.png"
    code, stdout, _ = run_cli(capsys, str(csv_path), "--json", "--out", str(out), "--plot", str(png))
    assert code == 0
    doc = json.loads(stdout)
    assert doc == json.loads(out.read_text()) and png.read_bytes()[:8] == PNG_MAGIC
    assert doc["format_version"] == 1 and len(doc["motors"]) == 4 and len(doc["flags"]) == 4
    assert doc["motors"][0]["thrust_curve"]["thr_mdl_fac"] is not None and doc["settings"]["mass_kg"] == 0.4
    before = out.read_text()
    code, stdout, err = run_cli(capsys, str(csv_path), "--out", str(out), "--mass-kg", "0.5")
    assert code == 2 and stdout == "" and "--force" in err and len(err.strip().splitlines()) == 1
    assert out.read_text() == before
    code, stdout, _ = run_cli(capsys, str(csv_path), "--out", str(out), "--mass-kg", "0.5", "--force")
    assert code == 0 and json.loads(out.read_text())["settings"]["mass_kg"] == 0.5
    assert "FLAG: motor 1 stops gaining speed at 7.60 %" in stdout and "THR_MDL_FAC" in stdout


def test_cli_step_log_plot_and_slow_log_warning_on_stderr(tmp_path, capsys, rng):
    s, _ = step_log(rng, dt=0.05, hold=1.0)
    path = write_csv(tmp_path / "steps.csv", ["t", "motor", "duty_pct", "rpm"],
                     [[f"{t:.4f}", 1, d, f"{r:.2f}"] for t, d, r in zip(s.t_s, s.duty_pct, s.rpm)])
    code, out, err = run_cli(capsys, str(path), "--plot", str(tmp_path / "steps.png"))
    assert code == 0 and "warning" in err and "tau/3" in err
    assert (tmp_path / "steps.png").read_bytes()[:8] == PNG_MAGIC


def test_cli_vrms_rows_give_table2_derived_columns(tmp_path, capsys):
    rows = [[m, d, v] for m, d, v in [(1, 5.4, 0.750), (1, 7.6, 0.898), (2, 5.4, 0.755), (2, 7.6, 0.899)]]
    code, out, _ = run_cli(capsys, str(write_csv(tmp_path / "t2.csv", ["motor", "duty_pct", "vrms_v"], rows)),
                           "--json")
    derived = json.loads(out)["derived"]
    assert code == 0 and [d["rpm"] for d in derived] == pytest.approx([787.5, 942.9, 792.75, 943.95])
    assert [d["deg_s"] for d in derived] == pytest.approx([4725.0, 5657.4, 4756.5, 5663.7])


def test_register_adds_motors_to_a_subparsers_group(tmp_path, capsys):
    parser = argparse.ArgumentParser(prog="quetzal calibrate")
    register(parser.add_subparsers())
    args = parser.parse_args(["motors", str(bench_csv(tmp_path / "b.csv", with_thrust=False)), "--kf", "5.8e-6"])
    assert args.func(args) == 0 and args.run is args.func
    assert "Duty, % of the PWM period" in capsys.readouterr().out


BAD = {
    "missing column": (["motor", "rpm"], [[1, 900]], "missing column duty_pct"),
    "no speed": (["motor", "duty_pct"], [[1, 6.0]], "missing column rpm"),
    "nan": (["motor", "duty_pct", "rpm"], [[1, 6.0, 900], [1, 6.2, "nan"]], "NaN"),
    "not a number": (["motor", "duty_pct", "rpm"], [[1, "six", 900]], "not a number"),
    "time backwards": (["t", "motor", "duty_pct", "rpm"], [[0.0, 1, 6.0, 900], [0.2, 1, 6.0, 900],
                                                          [0.1, 1, 6.0, 900]], "not increasing"),
    "mixed speed units": (["motor", "duty_pct", "rpm", "omega_rad_s"], [[1, 6.0, 900, 94]], "mixed units"),
    "duty as a fraction": (["motor", "duty_pct", "rpm"], [[1, 0.06, 900], [1, 0.07, 950]], "fraction"),
    "duty as microseconds": (["motor", "duty_pct", "rpm"], [[1, 1500, 900]], "microseconds"),
    "unitless thrust": (["motor", "duty_pct", "rpm", "thrust"], [[1, 6.0, 900, 1.0]], "no unit"),
    "motor not whole": (["motor", "duty_pct", "rpm"], [[1.5, 6.0, 900]], "whole number"),
    "never spins": (["motor", "duty_pct", "rpm"], [[1, 6.0, 0], [1, 7.0, 50]], "no motor spins"),
    "short row": (["motor", "duty_pct", "rpm"], [[1, 6.0]], "fields"),
    "header only": (["motor", "duty_pct", "rpm"], [], "no data rows"),
    "a ramp, no holds": (["t", "motor", "duty_pct", "rpm"], [[0.01 * i, 1, 5 + 0.1 * i, 100 * i] for i in range(20)],
                         "ramp"),
    "negative rpm": (["motor", "duty_pct", "rpm"], [[1, 6.0, -900]], "negative"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, case):
    header, rows, needle = BAD[case]
    code, out, err = run_cli(capsys, str(write_csv(tmp_path / "bad.csv", header, rows)))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err and "Traceback" not in err


@pytest.mark.parametrize("argv, needle", [
    (["/nonexistent/bench.csv"], "cannot read"),
    (["BENCH", "--esc-min-duty", "10", "--esc-max-duty", "5"], "must be below"),
    (["BENCH", "--mass-kg", "heavy"], "not a number"),
    (["BENCH", "--out", "/nonexistent/dir/out.json"], "folder does not exist"),
])
def test_bad_arguments_are_one_line_and_exit_2(tmp_path, capsys, argv, needle):
    path = str(bench_csv(tmp_path / "b.csv"))
    code, out, err = run_cli(capsys, *[path if a == "BENCH" else a for a in argv])
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and needle in err
