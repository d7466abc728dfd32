"""STATUSTEXT on the wire: chunks out, whole texts back, severity names; NUL-cut names."""
from __future__ import annotations

from ftsitl.mavlink import mavlink2
from ftsitl.mavlink.text import StatusText, StatusTextAssembler, c_string, statustexts

MAV = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)


def packed(msg):
    buf = msg.pack(MAV)
    MAV.seq = (MAV.seq + 1) & 0xFF
    return mavlink2.MAVLink(None).decode(bytearray(buf))


def test_statustext_chunks_are_joined():
    asm = StatusTextAssembler()
    whole = packed(MAV.statustext_encode(4, b"short"))
    assert asm.add(whole, (1, 1), 0.0).text == "short"
    a = "x" * 50
    c1 = packed(MAV.statustext_encode(4, a.encode(), 7, 0))
    c2 = packed(MAV.statustext_encode(4, b"tail", 7, 1))
    assert asm.add(c1, (1, 1), 0.0) is None
    assert asm.add(c2, (1, 1), 0.1) == StatusText(0.1, 1, 1, 4, a + "tail")


def test_a_long_text_goes_out_in_chunks_and_comes_back_whole():
    text = "FDD: " + "rotor 2 lost, " * 9
    msgs = statustexts(MAV, 2, text)
    assert len(msgs) == 3 and len({m.id for m in msgs}) == 1 and [m.chunk_seq for m in msgs] == [0, 1, 2]
    asm = StatusTextAssembler()
    whole = [asm.add(packed(m), (1, 1), 2.0) for m in msgs]
    assert whole[:2] == [None, None] and whole[2].text == text


def test_severity_names_and_c_strings():
    assert StatusText(0.0, 1, 1, mavlink2.MAV_SEVERITY_CRITICAL, "x").severity_name == "CRITICAL"
    assert StatusText(0.0, 1, 1, 42, "x").severity_name == "42"
    assert c_string(b"SIM_TICK\x00\x00junk") == "SIM_TICK" and c_string("MIS_ACC_RAD") == "MIS_ACC_RAD"
