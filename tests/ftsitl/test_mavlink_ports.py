"""ftsitl/mavlink/ports.py: PX4's multi-instance port conventions."""
import pytest

from ftsitl.mavlink.ports import gcs_links, instance_ports, sysid_of


def test_instance_i_is_sysid_i_plus_1_with_its_ports_offset_by_i():
    assert gcs_links(0) == [(14550, 18570), (14540, 14580)]
    assert gcs_links(3) == [(14550, 18573), (14543, 14583)]          # all share the GCS port
    assert gcs_links(3, gcs_port=40000) == [(40000, 18573), (14543, 14583)]
    assert sorted(instance_ports(2)) == [4562, 14542, 14562, 14582, 18572]
    assert sysid_of(2) == 3
    a, b = set(instance_ports(0)), set(instance_ports(1))
    assert not a & b                                                  # neighbours never share a port
    with pytest.raises(ValueError, match="expected 0..253"):
        gcs_links(254)                                                # sysid 255 is the GCS's
