"""A command's transaction without socket or clock (MAVSDK's rules): re-sending the same
message, matching only its ACK, IN_PROGRESS."""
from __future__ import annotations

import pytest
from fake_vehicle import packed

from groundstation.link import CommandTransaction, mavlink2

MAV = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)


def _tx(**kw):
    msg = MAV.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    return CommandTransaction(msg, target=(1, 1), own=(255, 190), **kw)


def _ack(cmd=400, result=0, src=(1, 1), to=(255, 190)):
    mav = mavlink2.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    return packed(mav.command_ack_encode(cmd, result, 0, 0, *to), mav)


def test_transaction_retries_the_same_message_four_times_then_times_out():
    tx = _tx(timeout_s=0.5, tries=4)
    first = tx.start(0.0)
    sent = [first]
    t = 0.0
    while not tx.done:
        t += 0.05
        again = tx.tick(t)
        if again is not None:
            sent.append(again)
    assert len(sent) == 4 and all(m is first for m in sent)        # same message: confirmation stays 0
    assert first.confirmation == 0
    assert tx.result is None and tx.tries == 4
    assert t == pytest.approx(2.0, abs=0.06)                       # simulated time: 4 x 0.5 s


def test_transaction_matches_only_its_ack():
    tx = _tx()
    tx.start(0.0)
    assert not tx.on_ack(_ack(cmd=22), (1, 1), 0.1)                 # other command
    assert not tx.on_ack(_ack(), (1, 25), 0.1)                      # other component
    assert not tx.on_ack(_ack(to=(255, 230)), (1, 1), 0.1)          # meant for another GCS
    assert tx.on_ack(_ack(to=(0, 0), result=mavlink2.MAV_RESULT_DENIED), (1, 1), 0.1)   # broadcast answer
    assert tx.done and tx.result == mavlink2.MAV_RESULT_DENIED
    assert not tx.on_ack(_ack(result=mavlink2.MAV_RESULT_ACCEPTED), (1, 1), 0.2)     # the end is the end
    assert tx.result == mavlink2.MAV_RESULT_DENIED


def test_in_progress_stops_the_resending_and_waits():
    tx = _tx(timeout_s=0.5, tries=4)
    tx.start(0.0)
    assert not tx.on_ack(_ack(result=mavlink2.MAV_RESULT_IN_PROGRESS), (1, 1), 0.2)
    assert tx.tick(0.8) is None and not tx.done                     # no resend, still waiting
    assert tx.on_ack(_ack(result=mavlink2.MAV_RESULT_ACCEPTED), (1, 1), 1.0)
    assert tx.result == mavlink2.MAV_RESULT_ACCEPTED


def test_in_progress_without_final_answer_times_out():
    tx = _tx(timeout_s=0.5, tries=4)
    tx.start(0.0)
    tx.on_ack(_ack(result=mavlink2.MAV_RESULT_IN_PROGRESS), (1, 1), 0.1)
    assert tx.tick(1.5) is None and not tx.done                     # waits the 3 tries left: to 1.6 s
    tx.tick(1.7)
    assert tx.done and tx.result is None
