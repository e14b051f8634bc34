#!/usr/bin/env python3
"""Write the `.npy` seeds of the `npy` and `raw_echoes` fuzz targets (standard library only).

The fuzz corpora keep no `.npy` (the real echoes stay in ../shared/echoes, and a seed is
cheaper to regenerate than to review), so the seeds are made here: `.ci/run` calls this
before fuzzing; by hand, `python3 fuzz/make_seeds.py`.
Each seed aims at one branch of the reader or the cochlea:
- npy/empty-0x7000.npy   a valid header with no rows;
- npy/matrix-2x3.npy     a small matrix with a negative zero and a subnormal;
- npy/vector-4.npy       a 1-D array of NaN, ±inf and 1e300 (refused as non-finite);
- raw_echoes/burst-40khz-1x7000.npy  99 samples of a 40 kHz burst at 1000 (300 kHz), then
  silence: the low-pass undershoot after a packet (raw bin 4 < 0, see raw_echoes.rs).
"""
import math
import os
import struct
import sys


def npy(shape, values):
    """Bytes of a little-endian float64 C-order .npy, version 1.0, header padded to 128."""
    dims = "(%s)" % ", ".join(str(d) for d in shape) if len(shape) != 1 else "(%d,)" % shape[0]
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': %s, }" % dims
    header = header.ljust(128 - 10 - 1) + "\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + struct.pack(
        "<%dd" % len(values), *values
    )


def main(root):
    burst = [0.0] * 7000
    for k in range(1, 100):
        burst[60 + k] = 1000.0 * math.sin(2 * math.pi * 40e3 / 300e3 * k)
    seeds = {
        "npy/empty-0x7000.npy": npy((0, 7000), []),
        "npy/matrix-2x3.npy": npy((2, 3), [1.0, -2.5, 3.25, 0.0, -0.0, 5e-324]),
        "npy/vector-4.npy": npy((4,), [math.nan, math.inf, -math.inf, 1e300]),
        "raw_echoes/burst-40khz-1x7000.npy": npy((1, 7000), burst),
    }
    for name, data in seeds.items():
        path = os.path.join(root, name)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "wb") as f:
            f.write(data)


if __name__ == "__main__":
    default_root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")
    main(sys.argv[1] if len(sys.argv) > 1 else default_root)
