"""inference.box_packing: where in the dispensing box the next drug is released, and the pile it leaves."""

import numpy as np
import pytest

from datasets.errors import ConfigError
from inference.box_packing import BoxPacker, PackingParams, footprint_corners, lying_extent

HALF = 0.13  # the cell's box: 260 x 260 mm inside


def _packer(**kw) -> BoxPacker:
    return BoxPacker([-0.39, 0.0, 0.0], np.eye(2), [2 * HALF, 2 * HALF], [-0.6, -0.8], PackingParams(**kw))


def _inside(spot, margin) -> bool:
    return bool(np.all(np.abs(spot.corners_box) <= HALF - margin + 1e-6))


def test_a_footprint_is_the_width_across_the_jaws_by_the_length_across_them():
    c = footprint_corners([1.0, 0.0], 0.05, 0.12)
    assert np.allclose(np.abs(c).max(axis=0), [0.025, 0.06])


def test_the_first_drug_goes_upstream_against_a_wall_lined_up_with_the_walls_on_the_bare_floor():
    p = _packer()
    spot = p.choose([np.cos(0.5), np.sin(0.5)], 0.05, 0.12)  # carried at 29 deg to the box's walls
    assert spot.support_m == 0.0 and _inside(spot, p.p.wall_margin_m)
    # the transfers arrive toward -y (the box axis nearest the swing's tangent): upstream is +y
    assert spot.corners_box[:, 1].max() == pytest.approx(HALF - p.p.wall_margin_m, abs=p.p.cell_m)
    edges = np.diff(np.vstack([spot.corners_box, spot.corners_box[:1]]), axis=0)
    assert np.allclose(np.min(np.abs(edges), axis=1), 0.0, atol=1e-9)  # every edge along a wall's direction


def test_filled_from_downstream_the_first_drug_goes_against_the_far_wall():
    p = _packer(fill_from="downstream")
    spot = p.choose([1.0, 0.0], 0.05, 0.12)
    # the transfers arrive toward -y: downstream is -y
    assert spot.corners_box[:, 1].min() == pytest.approx(-(HALF - p.p.wall_margin_m), abs=p.p.cell_m)


def test_ten_drugs_of_table_5_fill_the_floor_before_they_stack_and_never_overlap_on_it():
    p = _packer()
    sizes = [(0.07, 0.115, 0.04), (0.07, 0.125, 0.03), (0.06, 0.11, 0.025), (0.05, 0.095, 0.02),
             (0.06, 0.095, 0.03), (0.055, 0.10, 0.02), (0.035, 0.075, 0.035), (0.04, 0.075, 0.04),
             (0.03, 0.055, 0.03), (0.025, 0.05, 0.025)]  # fmt: skip
    on_floor = []
    for k, (across, along, height) in enumerate(sizes):
        spot = p.choose([np.cos(k), np.sin(k)], across, along)
        assert _inside(spot, p.p.wall_margin_m)
        assert spot.support_m == pytest.approx(p.height[p._mask(spot.corners_box - spot.corners_box.mean(0),
                                                               spot.corners_box.mean(0))].max(), abs=1e-6)
        if spot.support_m == 0.0:
            on_floor.append(p._mask(spot.corners_box - spot.corners_box.mean(0), spot.corners_box.mean(0)))
        p.record(spot, height)
    assert len(on_floor) >= 6  # greedy, first come; the release points kept off the tray side (toward_tray_m)
    assert not np.any(np.sum(on_floor, axis=0) > 1)  # no two drugs on the floor share a cell
    assert p.max_top() > 0.0 and len(p.placed) == 10


def test_two_drugs_side_by_side_on_the_floor_do_not_stack_on_each_others_gap():
    p = _packer(turns_deg=(0.0,))
    a = p.choose([1.0, 0.0], 0.05, 0.1)
    p.record(a, 0.03)
    b = p.choose([1.0, 0.0], 0.05, 0.1)
    p.record(b, 0.02)
    assert a.support_m == b.support_m == 0.0
    assert p.max_top() == pytest.approx(0.03)  # not 0.05: the second lies beside the first, not on it
    gap = np.abs(b.corners_box.mean(0) - a.corners_box.mean(0)).max() - 0.05  # edge to edge
    assert gap >= p.p.gap_m - p.p.cell_m


def test_a_full_box_stacks_where_the_pile_is_lowest_and_the_release_rises_above_it():
    p = _packer(turns_deg=(0.0,))
    first = p.choose([1.0, 0.0], 0.2, 0.2)  # one drug covers the floor
    p.record(first, 0.03)
    second = p.choose([1.0, 0.0], 0.05, 0.1)
    assert second.support_m == pytest.approx(0.03)
    assert p.local_top([[-0.39, 0.0]], 0.01)[0] == pytest.approx(0.03)
    assert p.local_top([[0.0, 0.0]], 0.05)[0] == 0.0  # outside the box: nothing recorded
    p.reset()
    assert p.max_top() == 0.0 and p.choose([1.0, 0.0], 0.05, 0.1).support_m == 0.0


def test_bad_packing_keys_name_the_key():
    with pytest.raises(ConfigError, match="box_packing: unknown key.*'wall_gap'"):
        PackingParams.from_config({"wall_gap": 0.01})
    with pytest.raises(ConfigError, match="fill_from: 'sideways' is not one of"):
        PackingParams.from_config({"fill_from": "sideways"})
    with pytest.raises(ConfigError, match="box_packing.enabled: expected true or false"):
        PackingParams.from_config({"enabled": "yes"})
    with pytest.raises(ConfigError, match="box_packing.gap_m: must be >= 0"):
        PackingParams.from_config({"gap_m": -0.01})
    assert PackingParams.from_config({"turns_deg": [0, 90]}).turns_deg == (0.0, 90.0)


def test_the_jaw_gap_tells_how_a_drug_lies_and_the_record_takes_its_measured_width():
    lia = (0.125, 0.07, 0.03)
    assert lying_extent("box", lia, 0.069) == (0.07, 0.125, 0.03)  # across its width: flat, 30 mm tall
    assert lying_extent("box", lia, 0.031) == (0.03, 0.125, 0.07)  # across its thickness: on its edge
    assert lying_extent("cylinder", (0.035, 0.075), 0.034) == (0.035, 0.075, 0.035)  # on its side
    assert lying_extent("cylinder", (0.035, 0.075), 0.074) == (0.075, 0.035, 0.035)  # along the jaws
    p = _packer(turns_deg=(0.0,), gap_m=0.0)
    spot = p.choose([1.0, 0.0], 0.07, 0.125)
    p.record(spot, 0.07, across_m=0.03)  # predicted 70 mm wide, held across 30 mm: on its edge
    cells = p.height > 0
    width = cells.any(axis=0).sum() * p.p.cell_m, cells.any(axis=1).sum() * p.p.cell_m
    assert sorted(width) == pytest.approx([0.03, 0.125], abs=2 * p.p.cell_m)
    assert p.max_top() == pytest.approx(0.07)
