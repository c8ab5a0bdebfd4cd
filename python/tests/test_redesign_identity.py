"""Bit-identity with a recorded baseline, for the pipeline redesign (issue 14).

This is the one kind of test that compares the code with its own earlier output, and it is meant
to: the redesign must change the structure and nothing the firmware computes. The baseline
(data/redesign-baseline.json) was recorded by tools/outputs_digest.py on the tree just before the
redesign began: the SHA-256 of every log array of every shipped scenario, and of everything the
node did with each input of the fuzz seed corpus (tools/outputs_digest.py --corpus DIR, with DIR
written by fuzz_corpus). The digests belong to this machine's compiler
and libm; on another platform the test skips rather than fail on float rounding. Once the
redesign has landed, this test and its baseline go (a change that means to alter behaviour would
have to re-record it, which defeats it).
"""

import json
import platform
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BASELINE = json.loads((Path(__file__).parent / "data" / "redesign-baseline.json").read_text())
sys.path.insert(0, str(ROOT / "tools"))
import outputs_digest  # noqa: E402

pytestmark = pytest.mark.skipif(platform.machine() != "x86_64" or sys.platform != "linux",
                                reason="the baseline's digests were recorded on x86_64 Linux")


@pytest.fixture(scope="module")
def scenarios_now():
    return outputs_digest.scenario_digests()


@pytest.mark.parametrize("scenario", sorted(BASELINE["scenarios"]))
def test_every_scenario_log_is_bit_identical_to_the_baseline(scenarios_now, scenario):
    now = scenarios_now[scenario]
    changed = [name for name, digest in BASELINE["scenarios"][scenario].items() if now.get(name) != digest]
    assert not changed, f"{scenario}: arrays that changed: {changed}"


def test_the_node_does_the_same_with_every_seed_input(tmp_path):
    """The seed corpus (fuzz_corpus writes it; the inputs the fuzzers add depend on the binary's
    coverage, so they are no fixed set) replayed through the node as fuzz_node.c feeds it."""
    import subprocess

    writer = ROOT / "build" / "fuzz" / "fuzz" / "fuzz_corpus"
    if not writer.is_file():
        pytest.skip("no fuzz_corpus (make fuzz-build builds it; make test runs it first)")
    subprocess.run([str(writer), str(tmp_path)], check=True)
    now = outputs_digest.corpus_digests(tmp_path)
    assert set(now) == set(BASELINE["corpus"])
    changed = sorted(name for name in now if now[name] != BASELINE["corpus"][name])
    assert not changed, f"inputs on which the node now does something else: {changed}"
