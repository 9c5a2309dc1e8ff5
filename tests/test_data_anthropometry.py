"""Subject scaling from de Leva (1996): mass balance, HAT lumping, names, prosthetic variant."""

from __future__ import annotations

import csv
import io

import pytest

from pyorchestrate.data.anthropometry import hat_lump, segment_mass_sum, subject_parameters
from pyorchestrate.data.gaitdata import dataset_path
from pyorchestrate.errors import UserError

BODY_NAMES = {"mHAT", "IHAT", "cHAT"} | {
    f"{n}[{i}]"
    for n in (
        "mThigh", "lThigh", "cThigh", "IThigh", "mShank", "lShank", "cShank", "IShank", "mFoot", "IFoot",
        "footComX", "footComY", "heelX", "heelY", "toeX", "toeY",
    )
    for i in (1, 2)
}  # fmt: skip


def _rows(sex: str) -> dict[str, dict[str, float]]:
    text = dataset_path("deleva_segments.csv").read_text()
    body = "\n".join(ln for ln in text.splitlines() if ln and not ln.startswith("#"))
    out = {}
    for r in csv.DictReader(io.StringIO(body)):
        if r["table"] == "deLeva1996_Table4" and r["sex"] == sex:
            out[r["segment"]] = {
                k: float(v)
                for k, v in r.items()
                if k in ("mass_frac", "com_frac_from_first_endpoint", "rg_trans", "length_frac_of_stature")
            }
    return out


@pytest.mark.parametrize("sex", ["male", "female"])
@pytest.mark.parametrize("mass,height", [(70.0, 1.75), (52.0, 1.58), (95.0, 1.93)])
def test_segment_masses_sum_to_body_mass(sex: str, mass: float, height: float) -> None:
    s = subject_parameters(mass, height, sex)
    assert set(s.parameters) == BODY_NAMES
    assert segment_mass_sum(s.parameters) == pytest.approx(mass, rel=1e-12)
    assert s.total_mass == mass


@pytest.mark.parametrize("sex", ["male", "female"])
def test_hat_lump_matches_direct_computation(sex: str) -> None:
    M, H = 70.0, 1.75
    r = _rows(sex)
    parts = ("Head", "Trunk", "Upper arm", "Forearm", "Hand", "Thigh", "Shank", "Foot")
    counts = (1, 1, 2, 2, 2, 2, 2, 2)
    k = 1.0 / sum(r[p]["mass_frac"] * c for p, c in zip(parts, counts, strict=True))
    L = {p: r[p]["length_frac_of_stature"] * H for p in r}
    m = {p: r[p]["mass_frac"] * M * k for p in r}
    # positions above the hip (mid-hip joint centre) along the trunk axis; arms hanging from mid-shoulder
    trunk_y = L["Trunk"] * (1 - r["Trunk"]["com_frac_from_first_endpoint"])
    head_y = L["Trunk 2"] + L["Head 2"] * (1 - r["Head 2"]["com_frac_from_first_endpoint"])
    sh = L["Trunk 3"]
    ua_y = sh - L["Upper arm"] * r["Upper arm"]["com_frac_from_first_endpoint"]
    fa_y = sh - L["Upper arm"] - L["Forearm"] * r["Forearm"]["com_frac_from_first_endpoint"]
    hd_y = sh - L["Upper arm"] - L["Forearm"] - L["Hand"] * r["Hand"]["com_frac_from_first_endpoint"]
    items = [
        (m["Trunk"], trunk_y, L["Trunk"] * r["Trunk"]["rg_trans"]),
        (m["Head 2"], head_y, L["Head 2"] * r["Head 2"]["rg_trans"]),
        (2 * m["Upper arm"], ua_y, L["Upper arm"] * r["Upper arm"]["rg_trans"]),
        (2 * m["Forearm"], fa_y, L["Forearm"] * r["Forearm"]["rg_trans"]),
        (2 * m["Hand"], hd_y, L["Hand"] * r["Hand"]["rg_trans"]),
    ]
    mt = sum(i[0] for i in items)
    c = sum(i[0] * i[1] for i in items) / mt
    inertia = sum(i[0] * (i[2] ** 2 + (i[1] - c) ** 2) for i in items)
    m_hat, c_hat, i_hat = hat_lump(M, H, sex)
    assert m_hat == pytest.approx(mt, rel=1e-12)
    assert c_hat == pytest.approx(c, rel=1e-12)
    assert i_hat == pytest.approx(inertia, rel=1e-12)
    # the HAT COM sits between the hip and the shoulders, like Winter's HAT (0.626 of GTR-shoulder)
    assert 0.15 * H < c_hat < 0.25 * H
    # the same head/trunk geometry through the alternative endpoints gives the same trunk COM and gyration
    alt = L["Trunk 2"] * (1 - r["Trunk 2"]["com_frac_from_first_endpoint"])
    assert alt == pytest.approx(trunk_y, abs=0.002 * H)


def test_scaling_laws() -> None:
    a = subject_parameters(70.0, 1.75, "male").parameters
    b = subject_parameters(2 * 70.0, 1.1 * 1.75, "male").parameters
    assert b["mThigh[1]"] == pytest.approx(2 * a["mThigh[1]"])
    assert b["lShank[2]"] == pytest.approx(1.1 * a["lShank[2]"])
    assert b["IHAT"] == pytest.approx(2 * 1.1**2 * a["IHAT"])
    assert a["heelX[1]"] < 0 < a["toeX[1]"] and a["heelY[1]"] < 0 and a["footComY[1]"] < 0


@pytest.mark.parametrize("side,idx,other", [("right", 1, 2), ("left", 2, 1)])
def test_prosthetic_side_is_lighter_and_intact_segments_unchanged(side: str, idx: int, other: int) -> None:
    intact = subject_parameters(70.0, 1.75, "male")
    amp = subject_parameters(70.0, 1.75, "male", amputation=side)
    pi, pa = intact.parameters, amp.parameters
    for name in pa:
        if not name.endswith(f"[{idx}]") or name.startswith(("mThigh", "lThigh", "cThigh", "IThigh")):
            assert pa[name] == pi[name], name
    pros = pa[f"mShank[{idx}]"] + pa[f"mFoot[{idx}]"]
    assert pros == pytest.approx(0.65 * (pi[f"mShank[{idx}]"] + pi[f"mFoot[{idx}]"]))
    assert pa[f"mFoot[{idx}]"] < pi[f"mFoot[{idx}]"] and pa[f"IShank[{idx}]"] < pi[f"IShank[{idx}]"]
    assert segment_mass_sum(pa) == pytest.approx(amp.total_mass, rel=1e-12)
    assert amp.total_mass < 70.0 and pa[f"mShank[{other}]"] == pi[f"mShank[{other}]"]
    assert any("assumption" in a for a in amp.assumptions)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"mass": 0.07, "height": 1.75, "sex": "male"}, "--mass"),
        ({"mass": 70, "height": 175, "sex": "male"}, "--height"),
        ({"mass": 70, "height": 1.75, "sex": "m"}, "--sex"),
        ({"mass": 70, "height": 1.75, "sex": "male", "amputation": "both"}, "--amputation"),
    ],
)
def test_bad_subject_input(kwargs: dict, match: str) -> None:
    with pytest.raises(UserError, match=match):
        subject_parameters(**kwargs)
