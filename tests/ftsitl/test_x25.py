"""ftsitl/x25.py: MAVLink's X.25 checksum kernels agree with pymavlink's."""
import numpy as np
from pymavlink.generator.mavcrc import x25crc

from ftsitl.x25 import x25, x25_byte


def test_the_checksum_is_pymavlinks():
    rng = np.random.default_rng(1)
    for n in (0, 1, 7, 250):
        data = rng.integers(0, 256, n, dtype=np.uint8)
        ref = x25crc(bytes(data))
        assert x25(data, 0, n, 0xFFFF) == ref.crc
        ref.accumulate([91])
        assert x25_byte(x25(data, 0, n, 0xFFFF), 91) == ref.crc
    data = np.arange(20, dtype=np.uint8)
    assert x25(data, 5, 12, 0xFFFF) == x25crc(bytes(data[5:12])).crc
