#!/usr/bin/env python3
"""Digests of what the firmware computes, for a redesign that must not change behaviour (issue 14).

  build/fuzz/fuzz/fuzz_corpus SEEDS && tools/outputs_digest.py --corpus SEEDS > digest.json

For every shipped scenario (scenarios/*.toml): the SHA-256 of each array of its log, run through
quetzal.sim with the real firmware in the loop. For every input of the fuzz seed corpus (the
format of firmware/fuzz/fuzz_node.c, as fuzz_corpus writes it): the SHA-256 of
everything the node did over the ticks, replayed through the cffi-compiled core — the bytes it
sent, its ESC pulses, armed flag, vehicle flags and failsafe, tick by tick.

Run it before a redesign and after: equal digests mean the same outputs bit for bit (on this
machine and compiler; the digests are not portable across platforms, and are not meant to be).
Issue 14's redesign was held to a baseline recorded this way by a test that went once it landed
(a test comparing the code with its own earlier output is otherwise a defect); git history has it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# The key fuzz_node.c signs with in its signing mode (bytes of "Quetzal fuzz key", then 0..15).
FUZZ_KEY = b"Quetzal fuzz key" + bytes(range(16))
FUZZ_SIGNING_TIME_10US = 30000000000
FUZZ_TICK_US = 100000


def scenario_digests() -> dict[str, dict[str, str]]:
    import numpy as np

    from quetzal import sim
    from quetzal.sim.log import FIELDS

    out = {}
    for path in sorted((ROOT / "scenarios").glob("*.toml")):
        log = sim.run(sim.load_scenario(path))
        out[path.stem] = {f.name: hashlib.sha256(np.ascontiguousarray(getattr(log, f.name)).tobytes()).hexdigest()
                          for f in FIELDS}
    return out


def node_replay_digest(data: bytes) -> str:
    """What fuzz_node.c's harness makes the node do with one corpus input, hashed."""
    from quetzal.core import ffi, lib

    h = hashlib.sha256()
    if not data:
        return h.hexdigest()
    signing = bool(data[0] & 1)
    capacity = lib.QZ_NODE_TX_MIN_CAPACITY if data[0] & 2 else 2 * lib.QZ_NODE_TX_MIN_CAPACITY
    node = ffi.new("QzNode *")
    if lib.qz_node_init(node, ffi.NULL, 1) != lib.QZ_OK:
        raise RuntimeError("qz_node_init failed")
    key = ffi.new("uint8_t[32]", FUZZ_KEY)
    if signing:
        lib.qz_node_set_signing_key(node, key, FUZZ_SIGNING_TIME_10US)
    tx = ffi.new("uint8_t[]", capacity)
    rx = ffi.new("uint8_t[]", 256)
    inp = ffi.new("QzNodeInputs *")
    for i in range(3):
        inp.gyro_counts[i] = 419
        inp.acc_counts[i] = 209 if i == 2 else 512
    inp.battery_v, inp.battery_a = 11.1, 1.0
    inp.tx, inp.tx_capacity = tx, capacity
    out = ffi.new("QzNodeOutputs *")
    pos, silent = 1, 10
    while pos < len(data) or silent > 0:
        chunk = 0
        if pos < len(data):
            chunk = min(data[pos], len(data) - pos - 1)
            pos += 1
        else:
            silent -= 1
        if chunk:
            ffi.memmove(rx, data[pos:pos + chunk], chunk)
        inp.rx, inp.rx_len = (rx if chunk else ffi.NULL), chunk
        pos += chunk
        lib.qz_node_step(node, inp, out)
        h.update(bytes(ffi.buffer(tx, out.tx_len)))
        h.update(bytes(ffi.buffer(ffi.addressof(out.vehicle.esc), ffi.sizeof("QzEscOutput"))))
        h.update(bytes([out.vehicle.armed, out.failsafe, out.link_ok]))
        h.update(int(out.vehicle.flags).to_bytes(4, "little"))
        inp.time_us += FUZZ_TICK_US
    return h.hexdigest()


def corpus_digests(corpus: Path) -> dict[str, str]:
    return {p.name: node_replay_digest(p.read_bytes()) for p in sorted(corpus.iterdir()) if p.is_file()}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--corpus", type=Path, default=None, help="a folder of fuzz_node inputs (the seeds)")
    args = p.parse_args(argv)
    doc = {"scenarios": scenario_digests()}
    if args.corpus is not None:
        doc["corpus"] = corpus_digests(args.corpus)
    json.dump(doc, sys.stdout, indent=1, sort_keys=True)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
