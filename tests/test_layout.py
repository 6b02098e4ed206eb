"""Every flat vector is declared once as a Layout: no overlaps, no gaps, offsets generated."""

from __future__ import annotations

import numpy as np
import pytest

from l1track.control import step as st
from l1track.dynamics import plant as pl
from l1track.engine import kernel as kn
from l1track.engine.results import COLUMNS
from l1track.engine.simulate import prepare_flight
from l1track.layout import Layout
from l1track.trajectories.library import Circle

LAYOUTS = [
    pl.STATE,
    pl.VEHICLE,
    pl.ENVIRONMENT,
    st.CONTROLLER,
    st.CONTROLLER_STATE,
    st.MEASUREMENT,
    st.SCRATCH,
    kn.FLIGHT,
    kn.SUMMARY,
    kn.LOG,
]


@pytest.mark.parametrize("lay", LAYOUTS, ids=[lay.name for lay in LAYOUTS])
def test_fields_tile_the_vector_without_overlap(lay: Layout) -> None:
    owner = np.full(lay.size, -1)
    for i, f in enumerate(lay.fields):
        assert (owner[f.start : f.stop] == -1).all(), f"{lay.name}.{f.name} overlaps"
        owner[f.start : f.stop] = i
    assert (owner >= 0).all(), f"{lay.name} has a gap"
    assert len(lay.column_names()) == lay.size


def test_bound_constants_are_the_layout_offsets() -> None:
    """Spot checks that the module-level integers numba compiles are the layouts' offsets."""
    assert (st.C_KP, st.C_KP_END) == st.CONTROLLER.span("K_P")
    assert st.S_THETA == st.CONTROLLER_STATE.at("theta_hat")
    assert pl.V_SPIN == pl.VEHICLE.at("rotor_spin") and pl.X_SIZE == pl.STATE.size
    assert kn.P_SIZE == pl.VEHICLE.size + st.CONTROLLER.size + kn.FLIGHT.size
    assert kn.L_SIZE == kn.LOG.size and set(COLUMNS) == {f.name for f in kn.LOG.fields}


def test_describe_names_every_field_of_P() -> None:
    P = prepare_flight(Circle(omega_rad_s=1.0), duration_s=8.0).P
    text = kn.describe(P)
    assert len(text.splitlines()) == (
        len(pl.VEHICLE.fields) + len(st.CONTROLLER.fields) + len(kn.FLIGHT.fields)
    )
    assert "controller[" in text and "model_mass_kg = 1" in text


def test_pack_and_unpack_round_trip_and_refuse_wrong_widths() -> None:
    lay = st.MEASUREMENT
    v = lay.pack({"position_w": [1, 2, 3], "quat_wb": [0, 0, 0, 1]})
    d = lay.unpack(v)
    np.testing.assert_array_equal(d["position_w"], [1, 2, 3])
    with pytest.raises(ValueError, match="takes 3 values"):
        lay.pack({"velocity_w": [1.0]})
    with pytest.raises(KeyError, match="no field"):
        lay.at("position")
    with pytest.raises(ValueError, match="declared twice"):
        Layout("x", [("a", 1), ("a", 2)])
