"""`quetzal bench sim`: its frame mapping, rotor geometry and divergence maths against scipy and the
conventions, a tiny cross-check against RotorPy, and the command's behaviour without RotorPy."""

import json
import math
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quetzal.bench import sim
from quetzal.cli import main

try:
    from quetzal.core import lib

    HAS_SIM = all(hasattr(lib, n) for n in ("qs_run", "qs_plant_init", "qs_plant_step"))
except ImportError:
    HAS_SIM = False

needs_sim = pytest.mark.skipif(not HAS_SIM, reason="the extension has no simulator yet")
F = np.diag(sim.FLIP)


def random_quats(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_rotorpy_quaternion_is_ours_seen_in_flu_and_nwu(rng):
    q = random_quats(rng, 50)
    ours = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()          # body FRD -> NED
    theirs = Rotation.from_quat(sim.quat_to_rotorpy(q)).as_matrix()     # body FLU -> NWU, scalar-last
    np.testing.assert_allclose(theirs, F @ ours @ F, atol=1e-12)
    np.testing.assert_allclose(sim.quat_from_rotorpy(sim.quat_to_rotorpy(q)), q, atol=0)


@pytest.mark.parametrize("angle", [1e-9, 1e-4, 0.3, 3.0])
def test_attitude_angle_is_the_rotation_between_them(rng, angle):
    qa = random_quats(rng, 20)
    axis = rng.normal(size=(20, 3))
    delta = Rotation.from_rotvec(angle * axis / np.linalg.norm(axis, axis=1, keepdims=True))
    qb = (Rotation.from_quat(qa[:, [1, 2, 3, 0]]) * delta).as_quat()[:, [3, 0, 1, 2]]
    np.testing.assert_allclose(sim.attitude_angle(qa, qb), angle, rtol=1e-6)
    # q and -q are the same attitude.
    np.testing.assert_allclose(sim.attitude_angle(qa, -qb), angle, rtol=1e-6)


def test_divergence_of_a_tiny_run():
    pos_a = np.array([[0.0, 0, -10], [0.1, 0, -10]])
    pos_b = np.array([[0.0, 0, -10], [0.1, 0.03, -10.04]])
    qa = np.array([[1.0, 0, 0, 0], [1.0, 0, 0, 0]])
    qb = np.array([[1.0, 0, 0, 0], [math.cos(0.05), 0, 0, math.sin(0.05)]])  # 0.1 rad about z
    dp, da = sim.divergence(pos_a, qa, pos_b, qb)
    np.testing.assert_allclose(dp, [0.0, 0.05], atol=1e-15)
    np.testing.assert_allclose(da, [0.0, math.degrees(0.1)], rtol=1e-12)


@pytest.mark.parametrize("frame, expected_xy", [
    (0, [(1, 0), (0, 1), (-1, 0), (0, -1)]),         # "+": 1 front, 2 right, 3 rear, 4 left
    (1, [(1, 1), (-1, 1), (-1, -1), (1, -1)]),       # "X": 1 front-right, then clockwise from above
])
def test_rotor_numbering_follows_the_conventions(frame, expected_xy):
    pos = sim.rotor_positions_frd(frame, 0.2)
    xy = np.array(expected_xy, float)
    np.testing.assert_allclose(pos[:, :2], 0.2 * xy / np.linalg.norm(xy, axis=1, keepdims=True), atol=1e-15)
    assert not pos[:, 2].any()


def test_rotor_sequence_is_hover_with_small_differentials():
    w = sim.rotor_sequence(5000, 1e-3, 400.0)
    assert w.shape == (5000, 4)
    np.testing.assert_allclose(w.mean(axis=1), 400.0, rtol=1e-12)  # differentials cancel in the sum
    assert np.abs(w / 400.0 - 1).max() < 0.05


def test_rotorpy_wrench_of_our_params_has_the_conventions_signs():
    multirotor = pytest.importorskip("rotorpy.vehicles.multirotor")
    kf, km, arm = 6e-6, 8e-8, 0.165
    vehicle = multirotor.Multirotor(sim.rotorpy_params(0.4, [2e-3, 2e-3, 4e-3], 0, arm, kf, km), aero=False)
    w = np.array([400.0, 410.0, 420.0, 430.0])
    force, moment = vehicle.compute_body_wrench(np.zeros(3), w, np.zeros(3))
    f = kf * w ** 2
    # docs/conventions.md in FRD: roll = -y F, pitch = x F, yaw = -kM w^2 (1, 3) + kM w^2 (2, 4).
    frd = np.array([arm * (f[3] - f[1]), arm * (f[0] - f[2]), km * (w[1] ** 2 + w[3] ** 2 - w[0] ** 2 - w[2] ** 2)])
    np.testing.assert_allclose(force * sim.FLIP, [0, 0, -f.sum()], rtol=1e-12)
    np.testing.assert_allclose(moment * sim.FLIP, frd, rtol=1e-12, atol=1e-15)


@needs_sim
def test_a_short_cross_check_agrees_to_integration_accuracy():
    pytest.importorskip("rotorpy.vehicles.multirotor")
    c = sim.cross_check(duration_s=0.2)
    assert c.max_rotation_deg > 0 and c.travel_m > 0
    assert c.max_position_divergence_m < 1e-6 and c.max_attitude_divergence_deg < 1e-5


@needs_sim
def test_without_rotorpy_the_command_prints_our_figures_and_one_note(monkeypatch, tmp_path, capsys):
    for name in ("rotorpy", "rotorpy.vehicles", "rotorpy.vehicles.multirotor"):
        monkeypatch.setitem(sys.modules, name, None)  # makes `import rotorpy...` raise ImportError
    out_file = tmp_path / "sim.json"
    code = main(["bench", "sim", "--duration", "0.2", "--repeats", "1", "--json", str(out_file)])
    out, err = capsys.readouterr()
    assert code == 0 and err == "" and "Traceback" not in out
    notes = [line for line in out.splitlines() if "note:" in line]
    assert len(notes) == 1 and "rotorpy" in notes[0]
    doc = json.loads(out_file.read_text())
    assert doc["quetzal"]["steps"] == 200 and doc["quetzal"]["steps_per_s"] > 0
    assert doc["rotorpy"] is None and doc["crosscheck"] is None and doc["ratio"] is None


@pytest.mark.parametrize("argv", [["bench", "sim", "--duration", "0"], ["bench", "sim", "--repeats", "x"]])
def test_bad_arguments_exit_2_with_one_line(capsys, argv):
    code = main(argv)
    _, err = capsys.readouterr()
    assert code == 2 and len(err.strip().splitlines()) == 1


@needs_sim
def test_the_timed_loop_is_a_real_hover():
    # The loop speed is measured on a vehicle that flies: armed, the throttle the bisection finds
    # gives the asked thrust/weight, and it hangs on the rope above its start (a refused arm once
    # timed an idle vehicle at throttle 1, thrust 0).
    throttle = sim.hover_throttle(1.05, tol=1e-2)
    _, steps, tw, height, tilt = sim._run_once(3.0, throttle)
    assert 0.2 < throttle < 0.6 and abs(tw - 1.05) < 0.03
    assert 0.1 < height < 1.0 and tilt < 1.0 and steps == 3000
