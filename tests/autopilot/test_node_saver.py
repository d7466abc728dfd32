"""The parameter file saved off the node's loop (autopilot/node/saver.py)."""
import json
import time

from autopilot.node.saver import BackgroundSaver
from autopilot.params import ParamStore


def _until(cond, timeout=5.0):
    end = time.monotonic() + timeout
    while not cond() and time.monotonic() < end:
        time.sleep(0.005)
    return cond()


def test_saves_in_the_background_newest_contents_and_closes(tmp_path):
    store = ParamStore(path=tmp_path / "p.json")
    saver = BackgroundSaver(store)
    for v in (0.4, 0.5, 0.6):
        store.set("MIS_ACC_RAD", v, save=False)
        n = saver.request()
    assert _until(lambda: saver.saved == n) and n == 3
    assert json.loads((tmp_path / "p.json").read_text())["MIS_ACC_RAD"] == 0.6
    store.set("MIS_ACC_RAD", 0.7, save=False)
    saver.request()
    saver.close()                                   # what is pending is written
    assert json.loads((tmp_path / "p.json").read_text())["MIS_ACC_RAD"] == 0.7
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.json"]


def test_without_a_file_every_request_is_done_at_once():
    saver = BackgroundSaver(ParamStore())
    assert saver.request() == 1 and saver.saved == 1
    saver.close()


def test_a_failing_save_is_said_once_and_tried_again(tmp_path):
    said = []
    blocked = tmp_path / "dir"
    store = ParamStore(path=blocked / "p.json")
    blocked.write_text("a file where the directory should be")
    saver = BackgroundSaver(store, said.append)
    saver.request()
    saver.request()
    assert _until(lambda: saver.failures >= 1) and saver.saved == 0
    blocked.unlink()
    n = saver.request()
    assert _until(lambda: saver.saved == n) and len(said) == 1 and "cannot save" in said[0]
    saver.close()
