"""The synthetic subjects: their proportions and appearance, drawn from anthropometric norms.

An :class:`Identity` is one subject's shape parameters (mm) and colours, drawn
deterministically from ``(name, sex, seed)`` by :func:`make_identity`;
:func:`identity_for` names the thesis's four subjects (3.3) and :func:`reference_identity`
is the mean face. :mod:`fourdface.synth.face` places the canonical chart in space for an
identity and an expression, :mod:`fourdface.synth.texture` paints it.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
import numpy.typing as npt

from fourdface.synth.plan import stream

SUBJECTS: dict[str, str] = {"A": "male", "B": "male", "C": "female", "D": "female"}
"""The four subjects of the thesis's captures (3.3) and their sex."""
RGB = tuple[float, float, float]


@dataclass(frozen=True)
class Identity:
    """One synthetic subject: proportions (mm unless noted) and appearance.

    Lengths are anthropometric: vertical ones along ``y``, widths full (both sides). The
    vertical lengths, ``eye_spacing``, ``eye_width`` (so the inter-ocular distance
    ``eye_spacing + 2 eye_width``), ``nose_width`` and ``mouth_width`` are exact on the
    neutral face's landmarks; the other widths and depths scale cross-sections and relief.
    Appearance colours are linear RGB in ``[0, 1]``; they drive
    :mod:`fourdface.synth.texture`.
    """

    name: str
    sex: str
    seed: int
    forehead_height: float  # hairline to nasion
    nose_length: float  # nasion to subnasale
    upper_lip_height: float  # subnasale to the mouth slit (stomion)
    lower_face_height: float  # stomion to menton (bottom of the chin)
    neck_length: float  # throat to the base of the neck (sternal notch)
    eye_level: float  # height of the eye line above the ear canals
    eye_spacing: float  # inner eye corners (endocanthion to endocanthion)
    eye_width: float  # one eye, inner to outer corner
    nose_width: float  # alar width
    mouth_width: float  # lip corner to lip corner
    head_width: float  # across the head at the ears (no ears)
    face_width: float  # across the cheekbones (bizygomatic)
    jaw_width: float  # across the jaw angles (bigonial)
    face_depth: float  # depth of the face's midline in front of the ear canals
    nose_projection: float  # nose tip ahead of the face
    brow_ridge: float  # supraorbital ridge prominence
    cheekbone: float  # zygomatic prominence
    chin_projection: float  # chin prominence
    upper_lip_fullness: float  # scale of the upper vermilion (1 = average male)
    lower_lip_fullness: float  # scale of the lower vermilion
    forehead_slope: float  # how far the hairline sits behind the brow
    eye_depth: float  # depth of the eye sockets
    neck_width: float  # across the neck
    shoulder_width: float  # across the shoulders
    ear_length: float
    ear_height: float  # ear raised (+) or lowered (-) from its average height
    ear_protrusion: float  # how far the ear rim stands out from the head
    skin_rgb: RGB
    lip_rgb: RGB
    hair_rgb: RGB
    iris_rgb: RGB
    clothing_rgb: RGB
    freckles: float  # 0-1, density of freckles
    stubble: float  # 0-1, beard shadow (0 for the female subjects)
    brow_density: float  # 0-1, eyebrow hair density
    long_hair: bool  # hair over the temples and behind the ears down to the neck

    @property
    def texture_seed(self) -> int:
        """A 32-bit seed of this identity's skin texture noise."""
        return zlib.crc32(f"{self.name}/{self.sex}/{self.seed}".encode())


SHAPE_STATS: dict[str, tuple[float, float, float]] = {
    "forehead_height": (62.0, 58.0, 5.0),
    "nose_length": (56.0, 51.0, 3.5),
    "upper_lip_height": (23.0, 21.0, 2.0),
    "lower_face_height": (46.0, 41.0, 3.0),
    "neck_length": (60.0, 55.0, 5.0),
    "eye_level": (10.0, 9.0, 2.0),
    "eye_spacing": (33.0, 31.5, 2.2),
    "eye_width": (30.0, 29.0, 1.4),
    "nose_width": (36.0, 32.0, 2.4),
    "mouth_width": (53.0, 49.0, 3.0),
    "head_width": (150.0, 142.0, 5.0),
    "face_width": (140.0, 130.0, 5.0),
    "jaw_width": (108.0, 96.0, 5.0),
    "face_depth": (92.0, 88.0, 3.0),
    "nose_projection": (22.0, 19.0, 2.0),
    "brow_ridge": (5.0, 2.5, 1.0),
    "cheekbone": (4.0, 4.5, 1.0),
    "chin_projection": (6.0, 5.0, 1.5),
    "upper_lip_fullness": (1.0, 1.15, 0.12),
    "lower_lip_fullness": (1.0, 1.1, 0.12),
    "forehead_slope": (14.0, 10.0, 3.0),
    "eye_depth": (7.0, 6.5, 1.0),
    "neck_width": (116.0, 100.0, 6.0),
    "shoulder_width": (370.0, 330.0, 15.0),
    "ear_length": (63.0, 58.0, 3.0),
    "ear_height": (0.0, 0.0, 3.0),
    "ear_protrusion": (17.0, 15.0, 3.0),
}
"""``(male mean, female mean, sd)`` of each shape parameter of :class:`Identity`, mm
(anthropometric norms of adults)."""
TEMPLATE = {name: stats[0] for name, stats in SHAPE_STATS.items()}
"""The template shape: every parameter at its male mean (the average male)."""

_SKIN_TONES: tuple[RGB, ...] = (
    (0.87, 0.70, 0.60),
    (0.80, 0.61, 0.50),
    (0.74, 0.55, 0.42),
    (0.62, 0.44, 0.32),
    (0.45, 0.31, 0.23),
)
_HAIR_COLOURS: tuple[RGB, ...] = (
    (0.05, 0.04, 0.04),
    (0.16, 0.10, 0.06),
    (0.30, 0.19, 0.10),
    (0.58, 0.44, 0.27),
    (0.42, 0.19, 0.09),
)
_IRIS_COLOURS: tuple[RGB, ...] = (
    (0.30, 0.17, 0.08),
    (0.42, 0.33, 0.17),
    (0.28, 0.40, 0.26),
    (0.33, 0.46, 0.62),
)


def make_identity(name: str, sex: str, seed: int) -> Identity:
    """Draw one identity, deterministically from ``(name, sex, seed)``.

    Shape parameters are normal around the sex's anthropometric mean (clipped to +-2 sd)
    and drawn independently, so identities differ in proportions, not only in scale; the
    eye width is then nudged so that the inter-ocular distance lies in 86-102 mm. Hair and
    iris colours are drawn among those common with the drawn skin tone.

    Parameters
    ----------
    name
        Subject name (any string).
    sex
        ``"male"`` or ``"female"``.
    seed
        Data-set seed.

    Returns
    -------
    Identity
    """
    if sex not in ("male", "female"):
        raise ValueError(f"sex must be 'male' or 'female', got {sex!r}")
    rng = stream(seed, "identity", name, sex)
    female = sex == "female"
    shape = {}
    for key, (male_mean, female_mean, sd) in SHAPE_STATS.items():
        z = float(np.clip(rng.normal(), -2.0, 2.0))
        shape[key] = (female_mean if female else male_mean) + sd * z
    iod = shape["eye_spacing"] + 2.0 * shape["eye_width"]
    shape["eye_width"] += 0.5 * float(np.clip(iod, 86.0, 102.0) - iod)
    tone = int(rng.integers(len(_SKIN_TONES)))
    skin = np.array(_SKIN_TONES[tone]) * rng.uniform(0.95, 1.05, 3)
    lip = skin * np.array([0.88, 0.66, 0.68]) + np.array([0.04, 0.0, 0.01])
    if female:
        lip = lip * np.array([1.04, 0.92, 0.96])
    # darker skin goes with darker hair and eyes
    hair_choices = len(_HAIR_COLOURS) if tone < 2 else (3 if tone == 2 else 2)
    iris_choices = len(_IRIS_COLOURS) if tone < 2 else (3 if tone == 2 else 1)
    hair = np.array(_HAIR_COLOURS[rng.integers(hair_choices)]) * rng.uniform(0.85, 1.15)
    iris = np.array(_IRIS_COLOURS[rng.integers(iris_choices)]) * rng.uniform(0.85, 1.1)
    hue = rng.uniform(0.0, 2.0 * np.pi)
    clothing = 0.35 + 0.25 * np.cos(hue + np.array([0.0, 2.1, 4.2]))
    return Identity(
        name=name,
        sex=sex,
        seed=seed,
        **shape,
        skin_rgb=_rgb(skin),
        lip_rgb=_rgb(lip),
        hair_rgb=_rgb(hair),
        iris_rgb=_rgb(iris),
        clothing_rgb=_rgb(clothing),
        freckles=float(rng.uniform(0.0, 1.0) ** 2),
        stubble=0.0 if female else float(rng.uniform(0.35, 0.95)),
        brow_density=float(rng.uniform(0.55, 1.0) * (0.8 if female else 1.0)),
        long_hair=female or bool(rng.uniform() < 0.15),
    )


@lru_cache(maxsize=1)
def reference_identity() -> Identity:
    """The mean face: every shape parameter at the mean of the male and female means
    (colours those of a drawn identity; shape only matters here)."""
    drawn = make_identity("reference", "female", 0)
    means = {key: 0.5 * (male + female) for key, (male, female, _) in SHAPE_STATS.items()}
    return replace(drawn, **means)


def identity_for(subject: str, seed: int) -> Identity:
    """The identity of a named subject.

    Subjects ``A``-``D`` have the sex of :data:`SUBJECTS`; any other name gets a sex drawn
    deterministically from the name.

    Parameters
    ----------
    subject
        Subject name.
    seed
        Data-set seed.

    Returns
    -------
    Identity
    """
    sex = SUBJECTS.get(subject)
    if sex is None:
        sex = ("male", "female")[zlib.crc32(subject.encode()) % 2]
    return make_identity(subject, sex, seed)


def _rgb(values: npt.ArrayLike) -> RGB:
    r, g, b = np.clip(np.asarray(values, dtype=np.float64), 0.0, 1.0)
    return (float(r), float(g), float(b))
