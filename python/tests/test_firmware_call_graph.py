"""No file of the firmware core calls into a file that calls back into it (issue 14).

The graph comes from the compiled objects of the host build (`make test` builds them before
pytest): a file depends on every file that defines a symbol it uses. Files that call each other
are one module cut in the wrong place (house style); this test fails CI on a new such pair.
"""

import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
import call_graph  # noqa: E402

OBJECTS = ROOT / "build" / "host" / "CMakeFiles" / "quetzal_core.dir" / "src"


def test_the_cycle_finder_finds_a_cycle_and_only_cycles():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert call_graph.cycles(g) == [["a", "b", "c"]]
    assert call_graph.cycles({"a": {"b"}, "b": set()}) == []


@pytest.mark.skipif(shutil.which("nm") is None, reason="no nm")
def test_the_core_has_no_call_cycle_between_files():
    if not OBJECTS.is_dir():
        pytest.skip("no host build (make c-test builds it; make test runs it first)")
    g = call_graph.graph(OBJECTS, ROOT / "firmware" / "src")
    assert len(g) >= 30  # the whole core was read
    assert call_graph.cycles(g) == []
