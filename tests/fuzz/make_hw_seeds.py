#!/usr/bin/env python3
"""Seed corpora of fuzz_hw_dsa_frames and fuzz_hw_wsg_frames: short byte
streams of valid packets (frames raw and RLE, configuration replies, WSG
commands and replies) with a few faults. First byte of each seed: the chunk
size / max-payload selector the targets read. Packets are built with the same
independent Python CRC as tests/fixtures/hw/make_weiss_crc_vectors.py.

    /usr/bin/python3 tests/fuzz/make_hw_seeds.py
"""
import os
import struct

here = os.path.dirname(os.path.abspath(__file__))
# The CRC and packet helpers of the fixture script (everything before its output).
src = open(os.path.join(here, "..", "fixtures", "hw", "make_weiss_crc_vectors.py")).read().split("vectors = {")[0]
ns = {}
exec(src, ns)
dsa_packet, wsg_packet = ns["dsa_packet"], ns["wsg_packet"]


def frame(texels, rle, ts=1000):
    p = struct.pack("<IB", ts, 1 if rle else 0)
    if not rle:
        return p + b"".join(struct.pack("<H", t) for t in texels)
    i = 0
    while i < len(texels):
        n = 1
        while n < 15 and i + n < len(texels) and texels[i + n] == texels[i]:
            n += 1
        p += struct.pack("<H", (n << 12) | texels[i])
        i += n
    return p


def write(target, name, data):
    d = os.path.join(here, "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


tex = [0] * 5 + [100, 2000, 4095, 4095, 4095, 7, 0]
matrix = struct.pack("<Hff HH 6s2sB fff fff f B", 0, 3.4, 3.4, 2, 3, b"\0" * 6, b"\0\0", 1, 0, 0, 0, 0, 0, 0, 250.0, 0)
write("fuzz_hw_dsa_frames", "raw_frames", b"\x05" + dsa_packet(0, frame(tex, False)) * 3)
write("fuzz_hw_dsa_frames", "rle_frames", b"\x83" + dsa_packet(0, frame(tex, True)) + dsa_packet(0, frame([0] * 12, True)))
write("fuzz_hw_dsa_frames", "config_replies",
      b"\x10" + dsa_packet(1, struct.pack("<HIBHBBBBIB", 0, 7, 1, 288, 0x80, 0, 0, 1, 0, 0)) +
      dsa_packet(2, struct.pack("<HHHBIB", 0, 2, 288, 1, 9, 0)) + dsa_packet(0x0B, matrix) + dsa_packet(3, b"\0\0"))
bad = bytearray(dsa_packet(0, frame(tex, False)))
bad[-1] ^= 0xFF
dropped = bytearray(dsa_packet(0, frame(tex, False)))
del dropped[8:11]
write("fuzz_hw_dsa_frames", "faults", b"\x01" + b"\x1b[5n\xaa" + bytes(bad) + bytes(dropped) + dsa_packet(0, frame(tex, False)))

w = lambda pid, payload: wsg_packet(pid, payload)  # noqa: E731
write("fuzz_hw_wsg_frames", "commands",
      b"\x07" + w(0x20, b"\0") + w(0x25, struct.pack("<ff", 40, 50)) + w(0x26, struct.pack("<ff", 100, 100)) +
      w(0x23, b"") + w(0x24, b"ack") + w(0x43, b"\0\0\0") + w(0x21, struct.pack("<Bff", 2, 10, 20)))
write("fuzz_hw_wsg_frames", "replies",
      b"\x20" + w(0x25, struct.pack("<H", 26)) + w(0x43, struct.pack("<Hf", 0, 52.5)) + w(0x25, struct.pack("<H", 0)) +
      w(0x21, struct.pack("<H", 16)) + w(0x24, struct.pack("<H", 0)) + w(0x45, struct.pack("<Hf", 0, 12.0)))
bad = bytearray(w(0x43, struct.pack("<Hf", 0, 52.5)))
bad[-2] ^= 0x11
write("fuzz_hw_wsg_frames", "faults", b"\x81" + bytes(bad) + b"\xaa\xaa" + w(0x22, struct.pack("<H", 0)))
