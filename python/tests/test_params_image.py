"""The firmware's parameter image (qz_params_image_*, docs/parameters.md "Stores") decoded with
Python's own struct and zlib, independently of the C reader: layout, names, values and CRC-32."""

import struct
import zlib

import numpy as np

from quetzal.core import ffi, lib


def _image(values):
    n = lib.qz_params_count()
    buf = ffi.new("uint8_t[]", lib.qz_params_image_size())
    length = ffi.new("size_t *")
    vals = ffi.new("float[]", [float(v) for v in values])
    assert lib.qz_params_image_write(vals, n, buf, len(buf), length) == lib.QZ_OK
    return bytes(ffi.buffer(buf, length[0]))


def _names():
    info = ffi.new("QzParamInfo *")
    out = []
    for i in range(lib.qz_params_count()):
        assert lib.qz_params_info(i, info) == lib.QZ_OK
        out.append((ffi.string(info.name).decode(), info.default_value))
    return out


def test_an_image_decodes_with_struct_and_zlib():
    table = _names()
    values = np.array([d for _, d in table], dtype=np.float32)
    values[5] += 0.25  # a non-default value too
    img = _image(values)
    magic, version, _reserved, count = struct.unpack_from("<4sBBH", img, 0)
    assert (magic, version, count) == (b"QZPI", 1, len(table))
    assert len(img) == 8 + 20 * count + 4
    (crc,) = struct.unpack_from("<I", img, len(img) - 4)
    assert crc == zlib.crc32(img[:-4])
    for k, (name, _) in enumerate(table):
        raw, value = struct.unpack_from("<16sf", img, 8 + 20 * k)
        assert raw.rstrip(b"\0").decode() == name and value == values[k]


def test_the_c_reader_refuses_an_image_python_corrupted():
    table = _names()
    img = bytearray(_image([d for _, d in table]))
    img[30] ^= 0x01
    vals = ffi.new("float[]", len(table))
    report = ffi.new("QzParamsImageReport *")
    assert lib.qz_params_image_read(bytes(img), len(img), vals, len(table), report) == lib.QZ_ERR_ARG
    # With a fresh CRC the image is valid, and byte 30 lies in the second record's name: that
    # name is now unknown, and its parameter missing.
    img[-4:] = struct.pack("<I", zlib.crc32(bytes(img[:-4])))
    assert lib.qz_params_image_read(bytes(img), len(img), vals, len(table), report) == lib.QZ_OK
    assert (report.loaded, report.unknown, report.missing) == (len(table) - 1, 1, 1)
