"""Synthetic subjects: identities, surfaces, landmarks, expressions, albedo and timelines."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fourdface.synth import chart, face, texture
from fourdface.synth import expression as xp
from fourdface.synth.face import Expression
from fourdface.synth.identity import Identity, identity_for, make_identity

SUBJECT_NAMES = ("A", "B", "C", "D")
# The scheme order this module was written against (thesis 5.5.1, fourdface's order).
EXPECTED_NAMES = (
    "eye_r_outer",
    "eye_r_inner",
    "eye_r_upper",
    "eye_r_lower",
    "eye_l_outer",
    "eye_l_inner",
    "eye_l_upper",
    "eye_l_lower",
    "nose_tip",
    "nose_alar_r",
    "nose_alar_l",
    "lip_corner_r",
    "lip_upper_r",
    "lip_upper_mid",
    "lip_upper_l",
    "lip_corner_l",
    "lip_lower_l",
    "lip_lower_mid",
    "lip_lower_r",
    "lip_inner_corner_r",
    "lip_inner_upper_r",
    "lip_inner_upper_mid",
    "lip_inner_upper_l",
    "lip_inner_corner_l",
    "lip_inner_lower_l",
    "lip_inner_lower_mid",
    "lip_inner_lower_r",
    "chin",
)
IDX = {name: i for i, name in enumerate(EXPECTED_NAMES)}


@pytest.fixture(scope="module")
def subjects() -> dict[str, Identity]:
    return {name: identity_for(name, 0) for name in SUBJECT_NAMES}


def grid(s_range: tuple[float, float], t_range: tuple[float, float], step: float):
    s, t = np.meshgrid(np.arange(*s_range, step), np.arange(*t_range, step))
    return s, t, np.column_stack([s.ravel(), t.ravel()])


def gap(points: np.ndarray, a: str, b: str) -> float:
    return float(np.linalg.norm(points[IDX[a]] - points[IDX[b]]))


def slit_height(identity: Identity, expr: Expression, side: float = -1.0) -> float:
    """3D distance between the upper and lower lid margins at the middle of one eye."""
    s = np.array([side * chart.S_EYE])
    _, upper, lower = chart.eye_margins(s)
    st = np.array([[s[0], upper[0] + 1e-6], [s[0], lower[0] - 1e-6]])
    p = face.surface(identity, st, expr)
    return float(np.linalg.norm(p[0] - p[1]))


# --------------------------------------------------------------------------------------
# Identities and landmarks
# --------------------------------------------------------------------------------------


def test_landmark_names_follow_the_scheme() -> None:
    landmarks = pytest.importorskip("fourdface.io.landmarks")
    assert tuple(landmarks.LANDMARK_NAMES) == EXPECTED_NAMES
    assert chart.LANDMARK_ST.shape == (28, 2)
    assert np.all(np.abs(chart.LANDMARK_ST) <= 1.0)


def test_identities_are_deterministic_and_distinct(subjects) -> None:
    assert identity_for("A", 0) == subjects["A"]
    assert make_identity("A", "male", 0) == subjects["A"]
    assert identity_for("A", 1) != subjects["A"]
    assert [subjects[n].sex for n in SUBJECT_NAMES] == ["male", "male", "female", "female"]
    assert len({subjects[n] for n in SUBJECT_NAMES}) == 4
    other = identity_for("Zoe", 7)
    assert other == identity_for("Zoe", 7) and other.sex in ("male", "female")
    with pytest.raises(ValueError, match="sex"):
        make_identity("X", "other", 0)


def test_surface_is_deterministic(subjects) -> None:
    st = np.random.default_rng(0).uniform(-1, 1, (5000, 2))
    expr = Expression(au6=0.5, au12=0.7, au26=0.3, rotation=np.array([0.1, 0.0, 0.0]))
    first = face.surface(subjects["C"], st, expr)
    assert first.shape == (5000, 3) and first.dtype == np.float64
    assert np.array_equal(first, face.surface(identity_for("C", 0), st, expr))
    assert np.isfinite(first).all()


def test_identities_differ_in_proportions_not_only_scale(subjects) -> None:
    ratios = []
    for identity in subjects.values():
        lm = face.landmarks(identity)
        eye_y = lm[[IDX["eye_r_inner"], IDX["eye_l_inner"]], 1].mean()
        face_height = eye_y - lm[IDX["chin"], 1]
        nose = eye_y - lm[IDX["nose_tip"], 1]
        mouth = lm[IDX["lip_corner_l"], 0] - lm[IDX["lip_corner_r"], 0]
        ratios.append((nose / face_height, mouth / face.inter_ocular_distance(identity)))
    ratios = np.array(ratios)
    spread = ratios.max(axis=0) - ratios.min(axis=0)
    assert np.all(spread / ratios.mean(axis=0) > 0.04)


def test_landmarks_are_plausible(subjects) -> None:
    for identity in subjects.values():
        lm = face.landmarks(identity)
        assert 85.0 <= face.inter_ocular_distance(identity) <= 105.0
        for name in EXPECTED_NAMES:
            if name.endswith("_r") or "_r_" in name:
                mirror = lm[IDX[name.replace("_r", "_l")]]
                assert abs(mirror[0] + lm[IDX[name], 0]) < 1e-6, name
                assert np.allclose(mirror[1:], lm[IDX[name], 1:]), name
                assert lm[IDX[name], 0] < 0.0, f"{name} is on the subject's right (x < 0)"
        y = lm[:, 1]
        assert y[IDX["chin"]] == y.min()
        assert lm[IDX["nose_tip"], 2] == lm[:, 2].max()
        assert 95.0 < lm[IDX["nose_tip"], 2] < 125.0
        assert y[IDX["eye_r_upper"]] > y[IDX["eye_r_inner"]] > y[IDX["eye_r_lower"]]
        assert y[IDX["eye_r_lower"]] > y[IDX["nose_tip"]] > y[IDX["lip_upper_mid"]]
        assert y[IDX["lip_corner_r"]] < y[IDX["nose_alar_r"]] < y[IDX["eye_r_lower"]]
        assert (
            y[IDX["lip_upper_mid"]] > y[IDX["lip_inner_upper_mid"]] >= y[IDX["lip_inner_lower_mid"]]
        )
        assert y[IDX["lip_inner_lower_mid"]] > y[IDX["lip_lower_mid"]] > y[IDX["chin"]]
        x = lm[:, 0]
        assert x[IDX["eye_r_outer"]] < x[IDX["eye_r_inner"]] < 0.0
        assert x[IDX["lip_corner_r"]] < x[IDX["nose_alar_r"]] < 0.0
        assert lm[IDX["eye_r_outer"], 2] < lm[IDX["eye_r_inner"], 2]
        # the lips touch when closed: inner contours coincide
        for a, b in (("inner_upper_mid", "inner_lower_mid"), ("inner_upper_r", "inner_lower_r")):
            assert gap(lm, f"lip_{a}", f"lip_{b}") < 1e-9


def test_identity_widths_are_exact(subjects) -> None:
    for identity in subjects.values():
        lm = face.landmarks(identity)
        assert np.isclose(lm[IDX["eye_l_inner"], 0] * 2.0, identity.eye_spacing, atol=0.01)
        iod = identity.eye_spacing + 2.0 * identity.eye_width
        assert np.isclose(face.inter_ocular_distance(identity), iod, atol=0.01)
        assert np.isclose(lm[IDX["nose_alar_l"], 0] * 2.0, identity.nose_width, atol=0.01)
        assert np.isclose(lm[IDX["lip_corner_l"], 0] * 2.0, identity.mouth_width, atol=0.01)


def test_canonical_landmarks_are_shared(subjects) -> None:
    expr = Expression(au12=0.6, au6=0.4)
    for identity in subjects.values():
        assert np.array_equal(
            face.landmarks(identity, expr), face.surface(identity, chart.LANDMARK_ST, expr)
        )
    # the chart, not the identity, names a point: other points follow the same rule
    st = np.array([[0.3, 0.2], [-0.5, 0.7]])
    a, b = (face.surface(subjects[n], st) for n in ("A", "C"))
    assert np.all(np.linalg.norm(a - b, axis=1) > 1.0)


# --------------------------------------------------------------------------------------
# Action units and pose
# --------------------------------------------------------------------------------------


def test_zero_intensities_are_neutral(subjects) -> None:
    st = np.random.default_rng(1).uniform(-1, 1, (3000, 2))
    zero = Expression(speech=np.zeros(3), rotation=np.zeros(3), translation=np.zeros(3))
    assert np.array_equal(face.surface(subjects["B"], st, zero), face.surface(subjects["B"], st))


def test_au12_pulls_lip_corners_up_out_and_back(subjects) -> None:
    for identity in subjects.values():
        neutral = face.landmarks(identity)
        smile = face.landmarks(identity, Expression(au12=1.0))
        for corner, outward in (("lip_corner_r", -1.0), ("lip_corner_l", 1.0)):
            move = smile[IDX[corner]] - neutral[IDX[corner]]
            assert 4.0 < move[1] < 12.0
            assert 1.0 < outward * move[0] < 8.0
            assert move[2] < 0.0
        assert abs(smile[IDX["lip_upper_mid"], 1] - neutral[IDX["lip_upper_mid"], 1]) < 2.0
        assert gap(smile, "lip_inner_upper_mid", "lip_inner_lower_mid") < 1e-9


def test_au6_raises_cheeks_and_narrows_the_eyes(subjects) -> None:
    cheek = np.array([[-0.33, 0.25], [0.33, 0.25]])
    for identity in subjects.values():
        lift = face.surface(identity, cheek, Expression(au6=1.0)) - face.surface(identity, cheek)
        assert np.all(lift[:, 1] > 1.0)
        widths = [slit_height(identity, Expression(au6=a)) for a in (0.0, 0.5, 1.0)]
        assert widths[0] > widths[1] > widths[2]
        assert 1.5 < widths[0] - widths[2] < 5.0
        assert 7.0 < widths[0] < 13.0


def test_blink_closes_the_lids(subjects) -> None:
    for identity in subjects.values():
        for expr in (Expression(au45=1.0), Expression(au45=1.0, au6=1.0, au1_2=1.0)):
            assert slit_height(identity, expr) < 1e-3
            assert slit_height(identity, expr, side=1.0) < 1e-3
        assert slit_height(identity, Expression(au45=0.5)) < 0.7 * slit_height(
            identity, Expression()
        )


def test_brow_raise_lifts_the_brows(subjects) -> None:
    brow = np.array([[-0.3, chart.T_BROW], [0.3, chart.T_BROW]])
    lift = face.surface(subjects["D"], brow, Expression(au1_2=1.0)) - face.surface(
        subjects["D"], brow
    )
    assert np.all(lift[:, 1] > 4.0)


def test_au26_and_speech_open_the_mouth(subjects) -> None:
    for identity in subjects.values():
        jaw = face.landmarks(identity, Expression(au26=1.0))
        assert gap(jaw, "lip_inner_upper_mid", "lip_inner_lower_mid") > 10.0
        assert gap(jaw, "lip_inner_upper_mid", "lip_inner_lower_mid") > gap(
            jaw, "lip_inner_upper_r", "lip_inner_lower_r"
        )
        parted = face.landmarks(identity, Expression(au25=1.0))
        assert 2.0 < gap(parted, "lip_inner_upper_mid", "lip_inner_lower_mid") < 8.0
        talk = face.landmarks(identity, Expression(speech=np.array([1.0, 0.0, 0.0])))
        assert gap(talk, "lip_inner_upper_mid", "lip_inner_lower_mid") > 4.0
        assert jaw[IDX["chin"], 1] < face.landmarks(identity)[IDX["chin"], 1] - 8.0


def test_pose_moves_the_head_rigidly(subjects) -> None:
    rotation, translation = np.array([0.2, -0.3, 0.1]), np.array([5.0, -3.0, 10.0])
    identity = subjects["A"]
    expr = Expression(au12=0.5, rotation=rotation, translation=translation)
    still = face.landmarks(identity, Expression(au12=0.5))
    moved = face.landmarks(identity, expr)
    assert np.allclose(moved, Rotation.from_rotvec(rotation).apply(still) + translation)
    chest = np.array([[0.0, -1.0], [0.5, -0.95]])
    shift = face.surface(identity, chest, expr) - face.surface(identity, chest)
    assert np.allclose(shift, translation)


def test_duchenne_marker_is_subtle(subjects) -> None:
    identity = subjects["C"]

    def centred(points: np.ndarray) -> np.ndarray:
        return points - points.mean(axis=0)

    def rms(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.sqrt(((a - b) ** 2).sum(axis=1).mean()))

    duchenne = face.landmarks(identity, Expression(au12=0.8, au6=0.48))
    non_duchenne = face.landmarks(identity, Expression(au12=0.8, au6=0.12))
    weaker = face.landmarks(identity, Expression(au12=0.6, au6=0.36))
    others = [centred(face.landmarks(subjects[n])) for n in ("A", "B", "D")]
    class_effect = rms(duchenne, non_duchenne)
    assert class_effect > 0.05
    assert class_effect < 0.5 * rms(duchenne, weaker)
    assert all(class_effect < 0.1 * rms(centred(face.landmarks(identity)), o) for o in others)


# --------------------------------------------------------------------------------------
# Holes and smoothness
# --------------------------------------------------------------------------------------


def test_hole_mask(subjects) -> None:
    identity = subjects["B"]
    _, _, st = grid((-0.3, 0.3), (-0.12, 0.0), 0.002)
    lens = chart.mouth_region(st)
    assert lens.sum() > 100
    assert not face.hole_mask(identity, st).any()
    for expr in (Expression(au26=1.0), Expression(au25=0.9, au26=0.35, au12=0.8)):
        holes = face.hole_mask(identity, st, expr)
        assert holes[lens].mean() > 0.9
        assert not holes[~lens].any()
    eyes = np.array([[-chart.S_EYE, chart.T_EYE], [chart.S_EYE, chart.T_EYE + 0.02]])
    nostrils = np.array([[-chart.S_NOSTRIL, chart.T_NOSTRIL], [chart.S_NOSTRIL, chart.T_NOSTRIL]])
    skin = np.array([[0.0, 0.8], [0.4, 0.2], [0.0, chart.T_CHIN]])
    for expr in (Expression(), Expression(au45=1.0)):
        assert face.hole_mask(identity, eyes, expr).all()
        assert face.hole_mask(identity, nostrils, expr).all()
        assert not face.hole_mask(identity, skin, expr).any()


def _spikes(points: np.ndarray, labels: np.ndarray, keep: np.ndarray, order: int) -> float:
    """Largest ratio of a grid difference of ``order`` to its two neighbours' (both axes).

    A jump (order 1) or a kink (order 2) between two samples makes its difference an
    isolated spike; on a C1 surface neighbouring differences are alike.
    """
    worst = 0.0
    for axis in (0, 1):
        p = np.moveaxis(points, axis, 0)
        lab, ok = np.moveaxis(labels, axis, 0), np.moveaxis(keep, axis, 0)
        d = np.linalg.norm(np.diff(p, n=order, axis=0), axis=-1)
        good = np.ones(d.shape, dtype=bool)
        for k in range(order + 1):
            good &= (lab[k : k + d.shape[0]] == lab[: d.shape[0]]) & ok[k : k + d.shape[0]]
        mid, side = d[1:-1], np.maximum(d[:-2], d[2:]) + (0.05 if order == 1 else 0.02)
        valid = good[1:-1] & good[:-2] & good[2:]
        worst = max(worst, float((mid / side)[valid].max()))
    return worst


def test_surface_is_smooth_away_from_the_slits(subjects) -> None:
    s, _, st = grid((-0.66, 0.66), (-0.45, 0.92), 0.0025)
    shape = s.shape
    keep = chart.face_region(st).reshape(shape)
    labels = np.zeros(st.shape[0], dtype=int)
    labels[chart.eyeball_region(st)] = 1
    labels[chart.mouth_region(st)] = 2
    labels[chart.nostril_region(st)] = 3
    skin = (labels == 0).reshape(shape)
    expr = Expression(
        au1_2=1.0,
        au6=1.0,
        au12=1.0,
        au25=1.0,
        au26=0.6,
        au45=0.5,
        speech=np.array([0.5, 0.3, 0.3]),
        rotation=np.array([0.1, 0.2, 0.05]),
    )
    for identity in (subjects["A"], subjects["D"]):
        points = face.surface(identity, st, expr).reshape(*shape, 3)
        assert _spikes(points, np.zeros(shape), keep & skin, 1) < 1.6
        assert _spikes(points, np.zeros(shape), keep & skin, 2) < 2.0
        # and the test does see the slits: across them the lids and lips jump
        assert _spikes(points, np.zeros(shape), keep, 1) > 3.0


# --------------------------------------------------------------------------------------
# Albedo
# --------------------------------------------------------------------------------------


def test_albedo_is_deterministic_and_in_range(subjects) -> None:
    st = np.random.default_rng(2).uniform(-1, 1, (20000, 2))
    expr = Expression(au6=0.7, au12=0.9, au25=0.8, au26=0.4, au1_2=0.3)
    for identity in subjects.values():
        rgb = texture.albedo(identity, st, expr)
        assert rgb.shape == (20000, 3) and rgb.dtype == np.float32
        assert rgb.min() >= 0.0 and rgb.max() <= 1.0
        assert np.array_equal(rgb, texture.albedo(identity_for(identity.name, 0), st, expr))
    assert not np.array_equal(texture.albedo(subjects["A"], st), texture.albedo(subjects["B"], st))


def test_albedo_has_fine_detail_on_the_face(subjects) -> None:
    rng = np.random.default_rng(3)
    centres = rng.uniform([-0.55, -0.35], [0.55, 0.85], (400, 2))
    centres = centres[chart.face_region(centres)][:60]
    patch = 3.0 / texture.MM_PER_S  # a 3 mm square, sampled every 0.15 mm
    offsets = np.stack(np.meshgrid(*[np.linspace(0.0, patch, 20)] * 2), -1).reshape(-1, 2)
    weights = np.array([0.3, 0.59, 0.11])
    points = (centres[:, None, :] + offsets[None]).reshape(-1, 2)
    for identity in subjects.values():
        luminance = (texture.albedo(identity, points) @ weights).reshape(len(centres), -1)
        contrast = luminance.std(axis=1) / luminance.mean(axis=1)
        assert contrast.min() > 0.008, identity.name
    # and it is smooth at low frequency: 3 cm apart on the forehead the mean tone is close
    a = texture.albedo(subjects["C"], np.array([0.1, 0.75]) + offsets).mean(axis=0)
    b = texture.albedo(subjects["C"], np.array([-0.1, 0.75]) + offsets).mean(axis=0)
    assert np.abs(a - b).max() < 0.05


def test_au6_marks_the_eye_corners_only(subjects) -> None:
    _, _, corners = grid((0.45, 0.6), (0.38, 0.55), 0.002)
    corners = np.vstack([corners, corners * [-1.0, 1.0]])
    _, _, forehead = grid((-0.4, 0.4), (0.7, 0.9), 0.01)
    for identity in subjects.values():
        neutral, smile = Expression(au12=0.8), Expression(au12=0.8, au6=0.8)
        change = np.abs(
            texture.albedo(identity, corners, smile) - texture.albedo(identity, corners, neutral)
        )
        assert change.max() > 0.03
        assert np.array_equal(
            texture.albedo(identity, forehead, smile), texture.albedo(identity, forehead, neutral)
        )


def test_open_mouth_is_dark(subjects) -> None:
    identity = subjects["A"]
    _, _, st = grid((-0.1, 0.1), (-0.08, -0.064), 0.002)
    st = st[chart.mouth_region(st)]
    closed = texture.albedo(identity, st).mean()
    wide = texture.albedo(identity, st, Expression(au26=1.0, au25=1.0))
    lips = texture.albedo(identity, np.array([[0.0, chart.T_MOUTH + 0.035]]))
    assert wide.min() < 0.5 * lips.mean() and closed < lips.mean()


def test_shade() -> None:
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    shading = texture.shade(normals, [0.0, 0.0, 2.0], ambient=0.25)
    assert np.allclose(shading, [1.0, 0.25, 0.25])


# --------------------------------------------------------------------------------------
# Timelines
# --------------------------------------------------------------------------------------


def test_smile_envelope() -> None:
    fps = 60
    env = xp.smile_envelope(300, 0.5, 1.5, 3.0, 4.5, fps)
    time = np.arange(300) / fps
    assert np.all(env[time <= 0.5] == 0.0) and np.all(env[time >= 4.5] == 0.0)
    assert np.all(env[(time >= 1.5) & (time <= 3.0)] == 1.0)
    assert np.abs(np.diff(env)).max() < 3.0 / (1.0 * fps)
    jittered = xp.smile_envelope(300, 0.5, 1.5, 3.0, 4.5, fps, rng=np.random.default_rng(0))
    apex = jittered[(time >= 1.5) & (time <= 3.0)]
    assert apex.min() >= 0.97 - 1e-9 and apex.std() > 0.0
    with pytest.raises(ValueError):
        xp.smile_envelope(300, 2.0, 1.0, 3.0, 4.0, fps)


def test_smile_track_plants_au6_only() -> None:
    fps = 60

    def au6_stats(duchenne: bool, scale: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """Per repetition: AU6 / AU12 peak ratio, and how late AU6 rises (s, at half peak)."""
        gains, lags = [], []
        for k in range(200):
            rng = np.random.default_rng([seed, k])
            track = xp.smile_track(
                240,
                fps,
                rng,
                xp.PosedSmile(duchenne=duchenne, open_mouth=False),
                xp.SmileDynamics(scale=scale),
            )
            gains.append(track.au6.max() / track.au12.max())
            if track.au6.max() > 0.0:
                half = [np.argmax(a >= 0.5 * a.max()) for a in (track.au6, track.au12)]
                lags.append((half[0] - half[1]) / fps)
        return np.array(gains), np.array(lags)

    (d, d_lag), (nd, nd_lag) = au6_stats(True, 1.0, 0), au6_stats(False, 1.0, 1)
    assert abs(d.mean() - 0.8) < 0.03 and abs(nd.mean() - 0.15) < 0.02
    assert abs(d_lag.mean() - 0.6) < 0.05 and np.abs(nd_lag).max() <= 1.0 / fps
    (half_d, half_d_lag) = au6_stats(True, 0.5, 0)
    assert abs(half_d.mean() - 0.475) < 0.03 and abs(half_d_lag.mean() - 0.3) < 0.05
    (control_d, control_d_lag), (control_nd, control_nd_lag) = (
        au6_stats(True, 0.0, 2),
        au6_stats(False, 0.0, 3),
    )
    assert abs(control_d.mean() - control_nd.mean()) < 0.02
    assert abs(control_d_lag.mean() - control_nd_lag.mean()) < 1.0 / fps
    rng = np.random.default_rng(5)
    track = xp.smile_track(300, 60, rng, xp.PosedSmile(duchenne=False, open_mouth=True))
    assert track.au25.max() > 0.8 and track.au26.max() > 0.3
    assert track.au45.max() == 0.0 and not track.rotation.any()
    rng = np.random.default_rng(5)
    closed = xp.smile_track(300, 60, rng, xp.PosedSmile(duchenne=True, open_mouth=False))
    assert closed.au25.max() == 0.0 and closed.au26.max() == 0.0
    assert np.allclose(closed.au12, track.au12)


def test_blink_speech_and_head_motion_tracks() -> None:
    rng = np.random.default_rng(4)
    fps, n = 60, 3600
    blinks = xp.blink_track(n, fps, rng, rate_per_min=15)
    assert 8 <= int(((blinks[1:] > 0.5) & (blinks[:-1] <= 0.5)).sum()) <= 25
    assert 0.0 <= blinks.min() and blinks.max() <= 1.0
    speaking = np.zeros(n, dtype=bool)
    speaking[600:3000] = True
    speech = xp.speech_track(n, fps, rng, speaking)
    assert speech.shape == (n, 3) and not speech[~speaking].any()
    jaw = speech[700:2900, 0] - speech[700:2900, 0].mean()
    freqs = np.fft.rfftfreq(jaw.size, 1.0 / fps)
    assert 3.5 <= freqs[np.argmax(np.abs(np.fft.rfft(jaw)))] <= 6.5
    rotation, translation = xp.head_motion_track(
        n, fps, rng, nods=[(2.0, 1.5)], shakes=[(10.0, 1.2)], tilt=[(20.0, 2.0)], drift=0.0
    )
    time = np.arange(n) / fps
    assert np.abs(rotation[(time > 2.0) & (time < 3.5), 0]).max() > np.deg2rad(3.0)
    assert np.abs(rotation[(time > 10.0) & (time < 11.2), 1]).max() > np.deg2rad(3.0)
    assert np.abs(rotation[(time > 20.0) & (time < 22.0), 2]).max() > np.deg2rad(3.0)
    assert not rotation[time < 2.0].any() and not translation.any()
    _, drifting = xp.head_motion_track(n, fps, rng)
    assert 0.5 < np.abs(drifting).max() < 10.0


def test_expression_track() -> None:
    n = 50
    track = xp.ExpressionTrack.build(n, au12=np.linspace(0, 1, n))
    assert track.n_frames == n and not track.au6.any()
    extra = xp.ExpressionTrack.build(n, au12=np.full(n, 0.5), rotation=np.full((n, 3), 0.1))
    both = track.plus(extra)
    assert both.au12.max() == 1.0 and np.allclose(both.rotation, 0.1)
    expr = both.at(10)
    assert isinstance(expr, Expression) and expr.au12 == pytest.approx(10 / 49 + 0.5)
    assert expr == both.at(10) and expr != track.at(10)
    assert both == track.plus(extra) and both != track
    assert expr.pose[0].shape == (3,) and np.allclose(expr.rotation, 0.1)
    assert np.array_equal(
        face.landmarks(identity_for("A", 0), xp.ExpressionTrack.neutral(3).at(1)),
        face.landmarks(identity_for("A", 0)),
    )
    with pytest.raises(ValueError, match="shape"):
        xp.ExpressionTrack.build(n, au6=np.zeros(n + 1))
    with pytest.raises(TypeError):
        xp.ExpressionTrack.build(n, au99=np.zeros(n))
    with pytest.raises(IndexError):
        track.at(n)
