"""The MAVSDK example of ``examples/`` run as it is, through this project's plugin (its test
function collected here, its ``sitl`` marker with it). The pymavlink example runs from a fresh
directory in test_plugin_install.py."""
import importlib.util

from groundstation.harness.processes import REPO_ROOT

_path = REPO_ROOT / "examples" / "test_mavsdk_mission_rotor_loss.py"
_spec = importlib.util.spec_from_file_location("ftsitl_example_mavsdk", _path)
_example = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_example)          # skips this module when MAVSDK is not installed

test_mavsdk_example_mission_after_a_rotor_loss = _example.test_mavsdk_mission_goes_on_after_a_rotor_loss
