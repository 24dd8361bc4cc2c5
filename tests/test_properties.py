"""Property-based robustness tests: hostile inputs against every binding of uavtrack._core.

The property, for every call: it either returns a valid result (finite float64 arrays of the
documented shape; for ``simulate`` a known status and finite recorded arrays, features NaN only
where not visible) or raises ValueError / TypeError (RankDeficientError is a ValueError) with a
non-empty message. Never a crash, another exception type, or NaN/inf in a successful output.

Each test runs in two regimes:

* ``moderate``: every finite float has |x| = 0 or 1e-9 <= |x| <= 1e6. Wrong shapes, wrong
  dtypes, NaN, inf, degenerate geometry (coincident / collinear points, points behind the
  camera, pitch at or near +-pi/2) are all drawn, but no number is large or small enough for
  double overflow to be an excuse.
* ``extreme``: the same plus huge (1e300, DBL_MAX) and tiny (1e-300, subnormal) numbers.

Examples are derandomized and no database is kept, so CI sees the same examples every run.
"""

from __future__ import annotations

import math
import warnings
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, currently_in_test_context, event, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import uavtrack as ut
from uavtrack import _core, presets
from uavtrack.simulation import ARRAY_FIELDS

# When a test fails, Hypothesis' pytest plugin imports hypothesis.extra._patching (libcst) to
# write an explicit-example patch; in some environments that import emits a DeprecationWarning
# (mypy_extensions.TypedDict) which filterwarnings=error turns into a pytest INTERNALERROR that
# aborts the whole run. Import it once here, with that warning silenced.
with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    try:
        import hypothesis.extra._patching  # noqa: F401
    except ImportError:  # libcst not installed: the plugin skips the patch quietly
        pass

MAXF = ut.MAX_FEATURES
PI = math.pi
DBL_MAX = np.finfo(np.float64).max

PROPS = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    database=None,
    phases=[Phase.explicit, Phase.generate, Phase.shrink],  # no "explain": it reruns failures
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large],
)
REGIMES = pytest.mark.parametrize("regime", ["moderate", "extreme"])

KNOWN_STATUSES = {
    "ok",
    "invalid_argument",
    "non_finite",
    "too_few_features",
    "too_many_features",
    "behind_camera",
    "collinear_features",
    "rank_deficient",
    "singular_attitude",
    "target_not_visible",
    "diverged",
    "ground_contact",
    "degenerate_view",
    "no_altimeter",
    "target_lost",
    "cancelled",
}


@pytest.fixture(autouse=True)
def _native_tracebacks(request):
    """Hypothesis formats every failing example through pytest's repr_failure while it
    shrinks; in the "auto"/"long" styles that re-parses this (large) module for each one
    (about 0.4 s a failure). The native style does not: shrinking a found bug gets ~10x faster."""
    option = request.config.option
    old = getattr(option, "tbstyle", "auto")
    option.tbstyle = "native"
    yield
    option.tbstyle = old


# --- calling and checking --------------------------------------------------------------------


def attempt(fn, *args, **kwargs):
    """(True, result) on success, (False, exc) for ValueError/TypeError with a message.
    Any other exception fails the test, naming the call."""
    name = getattr(fn, "__name__", repr(fn))
    try:
        result = fn(*args, **kwargs)
    except (ValueError, TypeError) as exc:
        assert str(exc).strip(), f"{name} raised {type(exc).__name__} without a message"
        _event(f"{name}: {type(exc).__name__}")
        return False, exc
    except Exception as exc:  # the property: no other exception type
        raise AssertionError(f"{name} raised {type(exc).__name__} (not ValueError/TypeError): {exc}") from exc
    _event(f"{name}: returned")
    return True, result


def _event(text: str) -> None:
    """Count outcomes (pytest --hypothesis-show-statistics shows how often calls succeed)."""
    if currently_in_test_context():
        event(text)


def finite_array(a, shape, what):
    assert isinstance(a, np.ndarray), f"{what}: not an ndarray but {type(a).__name__}"
    assert a.dtype == np.float64, f"{what}: dtype {a.dtype}"
    assert a.shape == shape, f"{what}: shape {a.shape}, expected {shape}"
    assert np.all(np.isfinite(a)), f"{what}: non-finite output on success: {a!r}"


def finite_float(x, what):
    assert isinstance(x, float), f"{what}: not a float but {type(x).__name__}"
    assert math.isfinite(x), f"{what}: non-finite output on success: {x!r}"


def rows_of(a) -> int:
    return np.asarray(a, dtype=np.float64).shape[0]


# --- number strategies ----------------------------------------------------------------------

SPECIAL = [0.0, -0.0, math.nan, math.inf, -math.inf]
MODERATE_EDGES = [1e-9, -1e-9, 1e6, -1e6, PI / 2, -PI / 2, PI, -PI, 1.0, -1.0]
EXTREME_EDGES = [1e300, -1e300, 1e-300, -1e-300, 5e-324, -5e-324, DBL_MAX, -DBL_MAX, 1e154, 1e-154, 2.2e-308]


def _moderate(x: float) -> float:
    """Map a finite float into {0} U [1e-9, 1e6] in magnitude (NaN/inf pass through)."""
    if not math.isfinite(x) or x == 0.0:
        return x
    if abs(x) < 1e-9:
        return math.copysign(1e-9, x)
    if abs(x) > 1e6:
        return math.copysign(1e6, x)
    return x


def plain(regime: str, lo: float, hi: float):
    """Finite floats in [lo, hi] (realistic values for the argument)."""
    s = st.floats(lo, hi, allow_nan=False, allow_infinity=False)
    return s.map(_moderate) if regime == "moderate" else s


def hostile(regime: str):
    """Any float the regime allows, NaN and inf included."""
    if regime == "moderate":
        return st.one_of(
            st.floats(-1e6, 1e6).map(_moderate),
            st.sampled_from(SPECIAL + MODERATE_EDGES),
        )
    return st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.sampled_from(SPECIAL + MODERATE_EDGES + EXTREME_EDGES),
    )


def num(regime: str, lo: float, hi: float):
    """Mostly realistic, sometimes hostile."""
    return st.one_of(plain(regime, lo, hi), plain(regime, lo, hi), hostile(regime))


NON_NUMERIC = st.one_of(
    st.none(),
    st.text(max_size=4),
    st.binary(max_size=4),
    st.just({}),
    st.just({"x": 1.0}),
    st.just(object()),
    st.just(["a", "b", "c"]),
    st.just([[1.0, 2.0], [3.0]]),  # ragged
    st.just(np.array([1j, 2.0, 3.0])),  # complex
    st.just(np.array([[1.0 + 2j, 0.5], [0.0, 1.0]])),
    st.just(np.array(["1.5", "x"])),
    st.just(np.array([None, 1.0, 2.0], dtype=object)),
    st.just(np.array([10**400, 1, 2], dtype=object)),  # int too large for a double
    st.just(np.zeros((2, 2), dtype=[("a", "f8"), ("b", "i4")])),  # structured
)

OTHER_DTYPES = [np.int64, np.int8, np.uint8, np.uint64, np.bool_, np.float32, np.float16, np.complex128]


def scalar_args(regime: str, lo: float, hi: float):
    """A Python argument where a float is expected: floats, plus ints, bools, NumPy scalars,
    0-d / 1-d arrays, strings, None, complex, huge ints, Fractions."""
    return st.one_of(
        num(regime, lo, hi),
        num(regime, lo, hi),
        num(regime, lo, hi),
        st.sampled_from(
            [
                None,
                "2.0",
                "abc",
                1j,
                10**400,
                -(10**400),
                Fraction(3, 2),
                np.float32(1.5),
                np.int64(3),
                True,
                0,
                7,
                -3,
                np.array(1.5),
                np.array([1.5]),
                np.array([1.5, 2.5]),
                np.float64(math.nan),
                np.complex128(1.0),
            ]
        ),
    )


# --- array strategies -----------------------------------------------------------------------


def _bad_shapes(cols: int):
    return st.sampled_from(
        [
            (),
            (cols,),
            (0,),
            (1,),
            (3, 1),
            (4, 1),
            (2, cols, 1),
            (1, 1, cols),
            (4, cols + 1),
            (3, cols - 1),
            (0, 0),
            (0, cols + 1),
            (2, 2, 2),
            (MAXF + 1, cols),
            (4 * MAXF, cols),
        ]
    )


SCALES = [1.0, 1.0, 1e300, 1e-300, 1e154, 1e-310, 1e200, -1e300, 1e308, 1e305]


def scaled(clean, cols: int):
    """Realistic arrays with each column (entry) scaled to huge or tiny magnitudes."""
    return st.tuples(clean, st.lists(st.sampled_from(SCALES), min_size=cols, max_size=cols)).map(
        lambda a: _times(a[0], np.asarray(a[1]))
    )


def _times(a, scale):
    """a * scale without NumPy's overflow/underflow warnings (inf inputs are wanted here)."""
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        return a * scale


def _per_column(bound, cols: int) -> tuple:
    return tuple(bound) if isinstance(bound, (tuple, list)) else (bound,) * cols


def _table(regime: str, n: int, cols: int, lo, hi, element):
    """(n, cols) float64 arrays whose column c is drawn from element(regime, lo[c], hi[c])."""
    lo, hi = _per_column(lo, cols), _per_column(hi, cols)
    return st.lists(st.tuples(*[element(regime, a, b) for a, b in zip(lo, hi)]), min_size=n, max_size=n).map(
        lambda rows: np.array(rows, dtype=np.float64).reshape(n, cols)
    )


def points(cols: int, regime: str, lo, hi, max_rows: int = MAXF + 1):
    """An argument where an (N, cols) float array is expected; lo / hi: realistic bounds,
    one for all columns or one per column."""
    lo, hi = _per_column(lo, cols), _per_column(hi, cols)
    rows = st.one_of(st.integers(0, 6), st.integers(0, max_rows))
    clean = rows.flatmap(lambda n: _table(regime, n, cols, lo, hi, plain))
    dirty = rows.flatmap(lambda n: _table(regime, n, cols, lo, hi, num))
    base = _table(regime, 1, cols, lo, hi, plain).map(lambda a: a[0])
    coincident = st.tuples(base, st.integers(1, MAXF + 1)).map(lambda bn: np.tile(bn[0], (bn[1], 1)))
    collinear = st.tuples(
        base,
        hnp.arrays(np.float64, (cols,), elements=plain(regime, -1.0, 1.0)),
        st.lists(plain(regime, -50.0, 50.0), min_size=1, max_size=MAXF + 1),
    ).map(lambda a: a[0] + np.outer(np.asarray(a[2]), a[1]))
    nearly_coincident = st.tuples(coincident, st.sampled_from([1e-12, 1e-9, 1e-6])).map(
        lambda c: c[0] + c[1] * (np.arange(c[0].size, dtype=float).reshape(c[0].shape) % 3)
    )
    wrong_shape = _bad_shapes(cols).flatmap(
        lambda shp: hnp.arrays(np.float64, shp, elements=plain(regime, min(lo), max(hi)))
    )
    other_dtype = st.tuples(st.sampled_from(OTHER_DTYPES), rows).flatmap(
        lambda dn: hnp.arrays(dn[0], (dn[1], cols))
    )
    as_lists = clean.map(lambda a: a.tolist())
    extra = [scaled(clean, cols)] * 5 if regime == "extreme" else []
    non_contiguous = clean.map(lambda a: np.repeat(a, 2, axis=0)[::2] if len(a) else a).map(
        lambda a: np.asfortranarray(a)
    )
    return st.one_of(
        clean,
        clean,
        clean,
        dirty,
        coincident,
        collinear,
        nearly_coincident,
        wrong_shape,
        other_dtype,
        as_lists,
        non_contiguous,
        NON_NUMERIC,
        *extra,
    )


def vectors(size: int, regime: str, lo: float, hi: float):
    """An argument where a (size,) float vector is expected."""
    clean = hnp.arrays(np.float64, (size,), elements=plain(regime, lo, hi))
    dirty = hnp.arrays(np.float64, (size,), elements=num(regime, lo, hi))
    wrong_shape = st.sampled_from(
        [(), (size - 1,), (size + 1,), (size, 1), (1, size), (0,), (size, size)]
    ).flatmap(lambda shp: hnp.arrays(np.float64, shp, elements=plain(regime, lo, hi)))
    other_dtype = st.sampled_from(OTHER_DTYPES).flatmap(lambda d: hnp.arrays(d, (size,)))
    as_tuple = st.tuples(*[num(regime, lo, hi)] * size)
    extra = [scaled(clean, size)] * 5 if regime == "extreme" else []
    return st.one_of(clean, clean, clean, dirty, as_tuple, wrong_shape, other_dtype, NON_NUMERIC, *extra)


PITCHES_NEAR_SINGULAR = [
    PI / 2,
    -PI / 2,
    PI / 2 - 1e-7,
    PI / 2 - 1e-6,
    PI / 2 - 1.001e-6,
    PI / 2 - 1e-5,
    PI / 2 + 1e-7,
    -PI / 2 + 1e-7,
    3 * PI / 2,
    float(np.nextafter(PI / 2, 0.0)),
    1.4,
    -1.4,
    1.57,
    -1.57,
]


def rpys(regime: str, tilt: float = 0.6):
    """Attitudes: mostly realistic, often at or near the Euler singularity, sometimes hostile."""
    near_singular = st.tuples(
        plain(regime, -tilt, tilt), st.sampled_from(PITCHES_NEAR_SINGULAR), plain(regime, -PI, PI)
    ).map(np.array)
    return st.one_of(vectors(3, regime, -tilt, tilt).map(_with_yaw_spread), near_singular)


def _with_yaw_spread(v):
    # yaw is not limited to the tilt range
    if isinstance(v, np.ndarray) and v.shape == (3,) and v.dtype == np.float64 and np.isfinite(v[2]):
        v = v.copy()
        v[2] *= 5.0 if abs(v[2]) < DBL_MAX / 5.0 else 1.0  # no overflow warning (filterwarnings = error)
    return v


@st.composite
def cameras(draw, regime: str):
    """The default camera, a random valid one, or one mutated invalid after construction."""
    kind = draw(st.sampled_from(["default", "default", "random", "mutated"]))
    cam = ut.Camera()
    if kind == "default":
        return cam
    if kind == "random":
        cam.focal_px = draw(plain(regime, 50.0, 600.0).filter(lambda x: x > 0))
        cam.width_px = draw(plain(regime, 10.0, 2000.0).filter(lambda x: x > 0))
        cam.height_px = draw(plain(regime, 10.0, 2000.0).filter(lambda x: x > 0))
        cam.u0_px = draw(plain(regime, 0.0, 1000.0))
        cam.n0_px = draw(plain(regime, 0.0, 1000.0))
        cam.enforce_fov = draw(st.booleans())
        return cam
    field = draw(st.sampled_from(["focal_px", "width_px", "height_px", "u0_px", "n0_px"]))
    setattr(cam, field, draw(hostile(regime)))
    return cam


# --- consistent scenes, then corrupted ------------------------------------------------------
# Random arrays rarely form a valid image; to reach the success paths, most vision inputs are
# an exact image of a random ground target (through uavtrack.observe) that is then corrupted
# (an entry replaced by a hostile value, rows duplicated / dropped / collapsed, reshaped, other
# dtype, scaled to huge or tiny magnitudes) or left as it is.


def _scene(pts, pos, rpy, vel, omega):
    """A consistent view (dict of every argument the vision bindings take), or None."""
    im = ut.observe(pts, pos, rpy, velocity=vel, body_rates=omega)
    vis = im.visible
    if vis.sum() < 3:
        return None
    px, flow = im.px[vis], im.px_rate[vis]
    try:
        virtual, vrate = ut.virtual_feature_velocities(px, flow, rpy, omega)
        yaw_rate = float(ut.euler_rates(rpy, omega)[2])
    except ValueError:
        return None
    R = ut.rotation_from_euler(rpy)
    return dict(
        points_I=pts[vis],
        position=pos,
        rpy=rpy,
        velocity=vel,
        body_rates=omega,
        px=px,
        flow=flow,
        virtual=virtual,
        vrate=vrate,
        height=float(-pos[2]),
        yaw=float(rpy[2]),
        yaw_rate=yaw_rate,
        points_C=(pts[vis] - pos) @ R,
        velocities_C=np.tile(-(R.T @ vel), (int(vis.sum()), 1)),
    )


def _scene_pool(size: int = 32) -> list:
    """Consistent views of random ground targets: 3..MAX_FEATURES points, heights 0.3-12 m,
    tilts up to 0.35 rad and, for every fifth, a pitch at or near the Euler singularity.
    The first is the paper's rectangle seen level from 2 m (what a failure shrinks towards)."""
    pool = [
        _scene(
            np.array(presets.RECTANGLE),
            np.array([0.0, 0.0, -2.0]),
            np.array([0.0, 0.0, 0.2]),
            np.zeros(3),
            np.zeros(3),
        )
    ]
    rng = np.random.default_rng(20201)
    near = [1.2, -1.2, 1.5, -1.5, PI / 2 - 1e-5, PI / 2 - 1.0001e-6]
    while len(pool) < size:
        n = int(rng.integers(3, MAXF + 1))
        pts = np.column_stack([rng.uniform(-0.6, 0.6, (n, 2)), np.zeros(n)])
        h = float(np.exp(rng.uniform(np.log(0.3), np.log(12.0))))
        pos = np.array([*(rng.uniform(-0.3, 0.3, 2) * h), -h])
        pitch = near[int(rng.integers(len(near)))] if len(pool) % 5 == 0 else rng.uniform(-0.35, 0.35)
        rpy = np.array([rng.uniform(-0.35, 0.35), pitch, rng.uniform(-PI, PI)])
        sc = _scene(pts, pos, rpy, rng.uniform(-2.0, 2.0, 3), rng.uniform(-1.0, 1.0, 3))
        if sc is not None:
            pool.append(sc)
    return pool


SCENE_POOL = _scene_pool()


def scenes(regime: str):
    """One consistent scene of the pool (cheap to draw and to shrink; regime-independent)."""
    return st.sampled_from(SCENE_POOL)


@st.composite
def corrupted(draw, clean, regime: str):
    """clean (an array) as it is, or corrupted in one of many ways."""
    a = np.array(clean, dtype=np.float64)
    ways = [
        "none",
        "none",
        "none",
        "none",
        "entry",
        "entry",
        "drop",
        "duplicate",
        "collapse",
        "collinear",
        "too_many",
        "empty",
        "reshape",
        "transpose",
        "dtype",
        "list",
        "non_numeric",
    ]
    if regime == "extreme":
        ways += ["scale"] * 6
    how = draw(st.sampled_from(ways), label="corruption")
    if how == "none":
        return a
    if how == "entry" and a.size:
        a = a.copy()
        a.flat[draw(st.integers(0, a.size - 1))] = draw(hostile(regime))
        return a
    if how == "drop" and a.ndim >= 1 and len(a):
        return a[: draw(st.integers(0, len(a) - 1))]
    if how == "duplicate" and a.ndim >= 1 and len(a):
        return np.concatenate([a, a[:1]])
    if how == "collapse" and a.ndim == 2 and len(a):
        return np.tile(a[:1], (len(a), 1)) + draw(st.sampled_from([0.0, 1e-13, 1e-9])) * np.arange(
            a.size
        ).reshape(a.shape)
    if how == "collinear" and a.ndim == 2 and len(a) >= 2:
        t = np.linspace(0.0, 1.0, len(a))[:, None]
        return a[:1] + t * (a[-1:] - a[:1])
    if how == "too_many" and a.ndim >= 1 and len(a):
        return np.resize(a, (MAXF + 1, *a.shape[1:]))
    if how == "empty":
        return a[:0]
    if how == "reshape":
        return a.reshape(-1) if draw(st.booleans()) else a[..., None]
    if how == "transpose":
        return a.T
    if how == "dtype":
        return a.astype(draw(st.sampled_from([np.float32, np.int64, np.bool_, np.complex128, object])))
    if how == "list":
        return a.tolist()
    if how == "non_numeric":
        return draw(NON_NUMERIC)
    if how == "scale" and regime == "extreme":
        if a.ndim == 0 or not a.size:
            return _times(a, draw(st.sampled_from(SCALES[2:])))
        per_entry = draw(st.lists(st.sampled_from(SCALES), min_size=a.shape[-1], max_size=a.shape[-1]))
        return _times(a, np.asarray(per_entry))
    return a


@st.composite
def scene_args(draw, regime: str, spec: dict):
    """Arguments from one consistent scene. spec: {argument: (scene key, fallback strategy)}.
    Usually 0, 1 or 2 arguments are spoiled (corrupted, or replaced by a draw of their
    fallback); the rest stay consistent, so the call can succeed."""
    sc = draw(scenes(regime), label="scene")
    names = list(spec)
    k = draw(st.sampled_from([0, 0, 1, 1, 1, 2]), label="spoiled count")
    spoiled = set(draw(st.permutations(names), label="spoil order")[:k])
    out = {}
    for name, (key, fallback) in spec.items():
        value = sc[key]
        if name in spoiled:
            if isinstance(value, np.ndarray):
                value = draw(
                    st.one_of(corrupted(value, regime), corrupted(value, regime), fallback), label=name
                )
            else:
                value = draw(st.one_of(fallback, hostile(regime)), label=name)
        out[name] = value
    return out


def image_args(regime: str) -> dict:
    return {
        "features_px": ("px", points(2, regime, 0.0, 160.0)),
        "flow_px": ("flow", points(2, regime, -500.0, 500.0)),
        "rpy": ("rpy", rpys(regime)),
        "body_rates": ("body_rates", vectors(3, regime, -10.0, 10.0)),
    }


# --- frames ---------------------------------------------------------------------------------


@REGIMES
@PROPS
@given(data=st.data())
def test_rotation_from_euler(regime, data):
    rpy = data.draw(st.one_of(rpys(regime), vectors(3, regime, -1e3, 1e3)), label="rpy")
    ok, R = attempt(ut.rotation_from_euler, rpy)
    if ok:
        finite_array(R, (3, 3), "R_IB")
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-9)


@st.composite
def rotation_matrices(draw, regime):
    kind = draw(st.sampled_from(["rotation", "rotation", "random", "shape"]))
    if kind == "rotation":
        rpy = draw(hnp.arrays(np.float64, (3,), elements=plain(regime, -PI, PI)))
        if draw(st.booleans()):
            rpy[1] = draw(st.sampled_from(PITCHES_NEAR_SINGULAR))
        R = ut.rotation_from_euler(rpy)
        # perturb a little: not exactly orthonormal
        return R + draw(st.sampled_from([0.0, 1e-12, 1e-6, 1e-3])) * np.ones((3, 3))
    if kind == "random":
        return draw(hnp.arrays(np.float64, (3, 3), elements=num(regime, -2.0, 2.0)))
    return draw(st.one_of(points(3, regime, -1.0, 1.0), NON_NUMERIC))


@REGIMES
@PROPS
@given(data=st.data())
def test_euler_from_rotation(regime, data):
    R = data.draw(rotation_matrices(regime), label="R_IB")
    ok, rpy = attempt(ut.euler_from_rotation, R)
    if ok:
        finite_array(rpy, (3,), "rpy")
        assert -PI <= rpy[0] <= PI and -PI <= rpy[2] <= PI
        assert -PI / 2 <= rpy[1] <= PI / 2


@REGIMES
@PROPS
@given(data=st.data())
def test_yaw_and_tilt_rotation(regime, data):
    yaw = data.draw(scalar_args(regime, -10.0, 10.0), label="yaw")
    roll = data.draw(scalar_args(regime, -PI, PI), label="roll")
    pitch = data.draw(
        st.one_of(scalar_args(regime, -PI, PI), st.sampled_from(PITCHES_NEAR_SINGULAR)), label="pitch"
    )
    ok, Rz = attempt(ut.yaw_rotation, yaw)
    if ok:
        finite_array(Rz, (3, 3), "yaw_rotation")
        np.testing.assert_allclose(Rz @ Rz.T, np.eye(3), atol=1e-9)
    ok, Rt = attempt(ut.tilt_rotation, roll, pitch)
    if ok:
        finite_array(Rt, (3, 3), "tilt_rotation")
        np.testing.assert_allclose(Rt @ Rt.T, np.eye(3), atol=1e-9)


@REGIMES
@PROPS
@given(data=st.data())
def test_euler_rate_functions(regime, data):
    rpy = data.draw(rpys(regime), label="rpy")
    rates = data.draw(vectors(3, regime, -20.0, 20.0), label="rates")
    ok, W = attempt(ut.euler_rate_matrix, rpy)
    if ok:
        finite_array(W, (3, 3), "euler_rate_matrix")
    ok, d = attempt(ut.euler_rates, rpy, rates)
    if ok:
        finite_array(d, (3,), "euler_rates")
    ok, w = attempt(ut.body_rates_from_euler_rates, rpy, rates)
    if ok:
        finite_array(w, (3,), "body_rates_from_euler_rates")


@REGIMES
@PROPS
@given(data=st.data())
def test_wrap_angle(regime, data):
    a = data.draw(scalar_args(regime, -100.0, 100.0), label="angle")
    ok, w = attempt(ut.wrap_angle, a)
    if ok:
        finite_float(w, "wrap_angle")
        assert -PI < w <= PI


# --- camera ---------------------------------------------------------------------------------


CAMERA_FIELDS = ["focal_px", "width_px", "height_px", "u0_px", "n0_px"]


@REGIMES
@PROPS
@given(data=st.data())
def test_camera_constructor(regime, data):
    kwargs = data.draw(
        st.dictionaries(
            st.sampled_from([*CAMERA_FIELDS, "enforce_fov"]),
            scalar_args(regime, 1.0, 500.0),
            max_size=4,
        ),
        label="kwargs",
    )
    if "enforce_fov" in kwargs and data.draw(st.booleans(), label="real bool"):
        kwargs["enforce_fov"] = data.draw(st.booleans())
    ok, cam = attempt(lambda: ut.Camera(**kwargs))
    if ok:
        cam.validate()  # a constructed camera is valid
        for f in CAMERA_FIELDS:
            finite_float(getattr(cam, f), f"camera.{f}")
        assert cam.focal_px > 0 and cam.width_px > 0 and cam.height_px > 0
        assert isinstance(cam.enforce_fov, bool)
        repr(cam)


@REGIMES
@PROPS
@given(data=st.data())
def test_project(regime, data):
    p = data.draw(points(3, regime, (-3.0, -3.0, 0.2), (3.0, 3.0, 10.0)), label="points_C")
    cam = data.draw(cameras(regime), label="camera")
    ok, px = attempt(ut.project, p, cam)
    if ok:
        finite_array(px, (rows_of(p), 2), "project")


@REGIMES
@PROPS
@given(data=st.data())
def test_pixel_velocity(regime, data):
    p = data.draw(points(3, regime, (-3.0, -3.0, 0.2), (3.0, 3.0, 10.0)), label="points_C")
    n = rows_of(p) if isinstance(p, np.ndarray) and p.ndim == 2 and p.dtype == np.float64 else 3
    v = data.draw(
        st.one_of(
            _table(regime, n, 3, -10.0, 10.0, plain),
            _table(regime, n, 3, -10.0, 10.0, num),
            points(3, regime, -10.0, 10.0),
        ),
        label="velocities_C",
    )
    cam = data.draw(cameras(regime), label="camera")
    ok, rate = attempt(ut.pixel_velocity, p, v, cam)
    if ok:
        finite_array(rate, (rows_of(p), 2), "pixel_velocity")


@REGIMES
@PROPS
@given(data=st.data())
def test_observe(regime, data):
    a = data.draw(
        scene_args(
            regime,
            {
                "points_I": ("points_I", points(3, regime, (-1.0, -1.0, -0.2), (1.0, 1.0, 0.2))),
                "position": (
                    "position",
                    st.one_of(
                        st.tuples(
                            plain(regime, -2.0, 2.0), plain(regime, -2.0, 2.0), plain(regime, 0.0, 5.0)
                        ),  # below
                        vectors(3, regime, -5.0, 5.0),
                    ),
                ),
                "rpy": ("rpy", rpys(regime)),
                "velocity": ("velocity", vectors(3, regime, -5.0, 5.0)),
                "body_rates": ("body_rates", vectors(3, regime, -5.0, 5.0)),
            },
        )
    )
    target, position, rpy, velocity, body_rates = (
        a[k] for k in ("points_I", "position", "rpy", "velocity", "body_rates")
    )
    n = (
        rows_of(target)
        if isinstance(target, np.ndarray) and target.ndim == 2 and target.dtype == np.float64
        else 3
    )
    point_velocities = data.draw(
        st.one_of(
            st.none(),
            _table(regime, n, 3, -2.0, 2.0, plain),
            _table(regime, n, 3, -2.0, 2.0, num),
            points(3, regime, -2.0, 2.0),
        ),
        label="point_velocities",
    )
    cam = data.draw(cameras(regime), label="camera")
    ok, im = attempt(
        ut.observe,
        target,
        position,
        rpy,
        velocity=velocity,
        body_rates=body_rates,
        point_velocities=point_velocities,
        camera=cam,
    )
    if ok:
        n = rows_of(target)
        vis = im.visible
        assert vis.dtype == np.bool_ and vis.shape == (n,)
        assert im.visible_count == int(vis.sum())
        px, rate = im.px, im.px_rate
        assert px.shape == (n, 2) and rate.shape == (n, 2)
        assert np.all(np.isnan(px[~vis])) and np.all(np.isnan(rate[~vis])), "not visible must be NaN"
        finite_array(px[vis], (int(vis.sum()), 2), "observe px (visible)")
        finite_array(rate[vis], (int(vis.sum()), 2), "observe px_rate (visible)")


@REGIMES
@PROPS
@given(data=st.data())
def test_reproject_to_virtual(regime, data):
    a = data.draw(
        scene_args(
            regime,
            {
                "features_px": ("px", points(2, regime, -100.0, 300.0)),
                "rpy": ("rpy", rpys(regime)),
            },
        )
    )
    px, rpy = a["features_px"], a["rpy"]
    cam = data.draw(cameras(regime), label="camera")
    ok, v = attempt(ut.reproject_to_virtual, px, rpy, cam)
    if ok:
        finite_array(v, (rows_of(px), 2), "reproject_to_virtual")


@REGIMES
@PROPS
@given(data=st.data())
def test_reprojection_jacobians(regime, data):
    a = data.draw(
        scene_args(
            regime,
            {
                "features_px": ("px", vectors(2, regime, -100.0, 300.0)),
                "rpy": ("rpy", rpys(regime)),
            },
        )
    )
    pixel, rpy = a["features_px"], a["rpy"]
    if isinstance(pixel, np.ndarray) and pixel.ndim == 2 and len(pixel):
        pixel = pixel[0]
    cam = data.draw(cameras(regime), label="camera")
    ok, out = attempt(ut.reprojection_jacobians, pixel, rpy, cam)
    if ok:
        v, J_px, J_rp = out
        finite_array(v, (2,), "v_px")
        finite_array(J_px, (2, 2), "J_v_px")
        finite_array(J_rp, (2, 2), "J_v_rp")


@REGIMES
@PROPS
@given(data=st.data())
def test_virtual_feature_velocities(regime, data):
    a = data.draw(scene_args(regime, image_args(regime)))
    px, flow, rpy, omega = a["features_px"], a["flow_px"], a["rpy"], a["body_rates"]
    cam = data.draw(cameras(regime), label="camera")
    ok, out = attempt(ut.virtual_feature_velocities, px, flow, rpy, omega, cam)
    if ok:
        v, vrate = out
        finite_array(v, (rows_of(px), 2), "virtual_px")
        finite_array(vrate, (rows_of(px), 2), "virtual_rate")


# --- metrology and velocity estimation ------------------------------------------------------


@st.composite
def metrology_params(draw, regime):
    kind = draw(st.sampled_from(["default", "default", "random", "mutated", "constant"]))
    p = ut.MetrologyParams()
    if kind == "default":
        return p
    if kind == "constant":
        p.height_mode = "constant"
        p.height_setpoint_m = draw(num(regime, 0.1, 20.0))
        return p
    if kind == "random":
        p.r_opt_px = draw(plain(regime, 1.0, 200.0))
        p.sigma = draw(plain(regime, 0.05, 1.0))
        p.collinearity_tol = draw(plain(regime, 0.0, 0.5))
        return p
    setattr(
        p,
        draw(st.sampled_from(["r_opt_px", "sigma", "height_setpoint_m", "collinearity_tol"])),
        draw(hostile(regime)),
    )
    return p


@REGIMES
@PROPS
@given(data=st.data())
def test_metrology_params_constructor(regime, data):
    kwargs = data.draw(
        st.dictionaries(
            st.sampled_from(["r_opt_px", "sigma", "height_setpoint_m", "collinearity_tol", "height_mode"]),
            scalar_args(regime, 0.0, 100.0),
            max_size=4,
        ),
        label="kwargs",
    )
    if "height_mode" in kwargs and data.draw(st.booleans()):
        kwargs["height_mode"] = data.draw(st.sampled_from(["circle", "constant", "Circle", "", "x" * 100]))
    ok, p = attempt(lambda: ut.MetrologyParams(**kwargs))
    if ok:
        p.validate()
        for f in ["r_opt_px", "sigma", "height_setpoint_m", "collinearity_tol"]:
            finite_float(getattr(p, f), f"params.{f}")
        assert 0 < p.sigma <= 1 and p.r_opt_px > 0 and p.height_setpoint_m > 0 and p.collinearity_tol >= 0
        assert p.height_mode in ("circle", "constant")


@REGIMES
@PROPS
@given(data=st.data())
def test_velocity_estimator_params_constructor(regime, data):
    use = data.draw(st.booleans())
    tol = data.draw(st.one_of(scalar_args(regime, 0.0, 1.0), plain(regime, 0.0, 0.999)), label="rank_tol")
    ok, p = attempt(lambda: ut.VelocityEstimatorParams(rank_tol=tol) if use else ut.VelocityEstimatorParams())
    if ok:
        p.validate()
        finite_float(p.rank_tol, "rank_tol")
        assert 0 <= p.rank_tol < 1


@st.composite
def estimator_params(draw, regime):
    p = ut.VelocityEstimatorParams()
    kind = draw(st.sampled_from(["default", "default", "random", "mutated"]))
    if kind == "random":
        p.rank_tol = draw(plain(regime, 0.0, 0.9))
    elif kind == "mutated":
        p.rank_tol = draw(hostile(regime))
    return p


def check_metrology(m, n, what):
    finite_array(m.virtual_px, (n, 2), f"{what}.virtual_px")
    finite_array(m.centroid_px, (2,), f"{what}.centroid_px")
    finite_float(m.radius_px, f"{what}.radius_px")
    assert m.radius_px >= 0
    finite_array(m.rho_V, (3,), f"{what}.rho_V")
    finite_array(m.delta_xi, (3,), f"{what}.delta_xi")
    finite_float(m.desired_height_m, f"{what}.desired_height_m")
    finite_float(m.height_error_m, f"{what}.height_error_m")
    assert m.desired_height_m > 0, f"{what}: desired height {m.desired_height_m} <= 0"
    assert m.delta_xi[2] == pytest.approx(-m.height_error_m, rel=1e-12, abs=1e-12)


HEIGHTS = (0.05, 30.0)


@REGIMES
@PROPS
@given(data=st.data())
def test_measure(regime, data):
    a = data.draw(
        scene_args(
            regime,
            {
                "features_px": ("px", points(2, regime, 0.0, 160.0)),
                "rpy": ("rpy", rpys(regime)),
                "height": ("height", scalar_args(regime, *HEIGHTS)),
            },
        )
    )
    px, rpy, h = a["features_px"], a["rpy"], a["height"]
    cam = data.draw(cameras(regime), label="camera")
    params = data.draw(metrology_params(regime), label="params")
    ok, m = attempt(ut.measure, px, rpy, h, cam, params)
    if ok:
        check_metrology(m, rows_of(px), "measure")


@REGIMES
@PROPS
@given(data=st.data())
def test_measure_virtual(regime, data):
    a = data.draw(
        scene_args(
            regime,
            {
                "virtual_px": ("virtual", points(2, regime, -150.0, 150.0)),
                "height": ("height", scalar_args(regime, *HEIGHTS)),
                "yaw": ("yaw", scalar_args(regime, -10.0, 10.0)),
            },
        )
    )
    v, h, yaw = a["virtual_px"], a["height"], a["yaw"]
    cam = data.draw(cameras(regime), label="camera")
    params = data.draw(metrology_params(regime), label="params")
    ok, m = attempt(ut.measure_virtual, v, h, yaw, cam, params)
    if ok:
        check_metrology(m, rows_of(v), "measure_virtual")


def check_velocity_estimate(e, what):
    finite_array(e.delta_v, (3,), f"{what}.delta_v")
    finite_array(e.delta_v_V, (3,), f"{what}.delta_v_V")
    finite_array(e.singular_values, (3,), f"{what}.singular_values")
    assert np.all(e.singular_values >= 0) and np.all(np.diff(e.singular_values) <= 0)
    assert e.rank == 3, f"{what}: success with rank {e.rank}"
    finite_float(e.condition_number, f"{what}.condition_number")
    assert e.condition_number >= 1.0 - 1e-12


@REGIMES
@PROPS
@given(data=st.data())
def test_estimate_relative_velocity(regime, data):
    a = data.draw(
        scene_args(
            regime,
            {
                "virtual_px": ("virtual", points(2, regime, -150.0, 150.0)),
                "virtual_rate": ("vrate", points(2, regime, -500.0, 500.0)),
                "height": ("height", scalar_args(regime, *HEIGHTS)),
                "yaw": ("yaw", scalar_args(regime, -10.0, 10.0)),
                "yaw_rate": ("yaw_rate", scalar_args(regime, -10.0, 10.0)),
            },
        )
    )
    v, rate, h, yaw, yaw_rate = (a[k] for k in ("virtual_px", "virtual_rate", "height", "yaw", "yaw_rate"))
    cam = data.draw(cameras(regime), label="camera")
    params = data.draw(estimator_params(regime), label="params")
    ok, e = attempt(ut.estimate_relative_velocity, v, rate, h, yaw, yaw_rate, cam, params)
    if ok:
        check_velocity_estimate(e, "estimate_relative_velocity")
    elif isinstance(e, ut.RankDeficientError):
        assert e.rank < 3
        assert np.asarray(e.singular_values).shape == (3,)


@REGIMES
@PROPS
@given(data=st.data())
def test_estimate_relative_velocity_from_image(regime, data):
    a = data.draw(
        scene_args(regime, {**image_args(regime), "height": ("height", scalar_args(regime, *HEIGHTS))})
    )
    px, flow, rpy, omega, h = (a[k] for k in ("features_px", "flow_px", "rpy", "body_rates", "height"))
    cam = data.draw(cameras(regime), label="camera")
    params = data.draw(estimator_params(regime), label="params")
    ok, e = attempt(ut.estimate_relative_velocity_from_image, px, flow, rpy, omega, h, cam, params)
    if ok:
        check_velocity_estimate(e, "estimate_relative_velocity_from_image")


@REGIMES
@PROPS
@given(data=st.data())
def test_interaction_matrix(regime, data):
    a = data.draw(
        scene_args(
            regime,
            {
                "virtual_px": ("virtual", points(2, regime, -150.0, 150.0)),
                "height": ("height", scalar_args(regime, *HEIGHTS)),
            },
        )
    )
    v, h = a["virtual_px"], a["height"]
    cam = data.draw(cameras(regime), label="camera")
    ok, out = attempt(ut.interaction_matrix, v, h, cam)
    if ok:
        L_v, L_psi = out
        n = rows_of(v)
        finite_array(L_v, (2 * n, 3), "L_v")
        finite_array(L_psi, (2 * n,), "L_psi")


# --- scenario configs -----------------------------------------------------------------------

BASE = presets.hover(duration_s=0.1)
BASE_CONFIG = BASE.to_config()
CHOICES = {
    "disturbance": ["none", "paper", "constant"],
    "actuator": ["ideal", "rotors"],
    "height_mode": ["circle", "constant"],
    "switching": ["vector", "axis"],
    "target_path": ["static", "circle", "s", "line", "constant", "escape"],
    "controller": ["gs-pd", "pd"],
    "robust_loops": ["both", "position", "attitude"],
    "camera_model": ["ideal"],  # "rendered" runs Python per frame: tests/test_vision_closed_loop.py
}
RATE_FIELDS = {"plant_rate_hz", "attitude_rate_hz", "camera_rate_hz", "record_rate_hz"}
# Values for the rates that keep a run short (at most 2 kHz plant rate) plus invalid ones.
RATE_VALUES = [
    1000.0,
    1000.0,
    500.0,
    2000.0,
    100.0,
    50.0,
    250.0,
    0.0,
    -1.0,
    math.nan,
    math.inf,
    1e300,
    999.7,
    1e-300,
    3.0,
]


# Numbers a config field cannot hold: a seed beyond uint64, an int beyond double range, a NumPy
# complex scalar, a 1-d array where a scalar is expected.
WILD_SEEDS = [2**64, 2**70]
WILD_SCALARS = [10**400, np.complex128(1.0), np.array([1.0, 2.0])]


def _field_value(name: str, default, regime: str, wild: bool = False):
    """A strategy of hostile values for one Scenario field. ``wild``: include the numbers of
    WILD_SEEDS / WILD_SCALARS (test_config_numbers_that_do_not_fit covers them directly)."""
    if name == "duration_s":
        # short runs only, or invalid (never a valid long one: a hang is not what we test)
        return st.one_of(
            st.floats(0.005, 0.3), st.sampled_from([0.0, -1.0, math.nan, math.inf, -math.inf, "0.1", None])
        )
    if name in RATE_FIELDS:
        return st.sampled_from(RATE_VALUES)
    if name == "seed":
        return st.one_of(
            st.integers(0, 2**64 - 1),
            st.sampled_from([-1, 1.0, True, "1", None, *(WILD_SEEDS if wild else [])]),
        )
    if name == "target_points":
        # the ground plane z = 0, including degenerate sets; sometimes off the plane or malformed
        ground = points(2, regime, -1.0, 1.0, max_rows=MAXF + 1).map(
            lambda a: (
                np.column_stack([a, np.zeros(len(a))])
                if isinstance(a, np.ndarray) and a.ndim == 2 and a.shape[1] == 2 and a.dtype == np.float64
                else a
            )
        )
        return st.one_of(ground, ground, points(3, regime, -1.0, 1.0))
    if name in CHOICES:
        return st.one_of(st.sampled_from(CHOICES[name]), st.sampled_from(["", "PAPER", None, 3]))
    if isinstance(default, bool):
        return st.one_of(st.booleans(), st.sampled_from([0, 1, "yes", None]))
    if isinstance(default, tuple):
        d = np.asarray(default, dtype=float)
        scale = float(np.max(np.abs(d))) if np.any(d) else 1.0
        near = st.tuples(*[plain(regime, -3 * scale, 3 * scale)] * 3)
        return st.one_of(
            near,
            near,
            st.tuples(*[num(regime, -3 * scale, 3 * scale)] * 3),
            st.sampled_from(
                [(1.0, 2.0), (1.0, 2.0, 3.0, 4.0), (), "abc", None, (1.0, "x", 2.0), (1j, 0.0, 0.0)]
            ),
        )
    if isinstance(default, int):  # counts (gate_height_reset_frames)
        return st.one_of(st.integers(-3, 50), st.sampled_from([1.5, True, "3", None, 2**70]))
    if isinstance(default, float):
        scale = abs(default) if default and math.isfinite(default) else 1.0
        return st.one_of(
            plain(regime, 0.0, 3 * scale),
            plain(regime, -3 * scale, 3 * scale),
            hostile(regime),
            st.sampled_from(["1.0", None, True, 1j, *(WILD_SCALARS if wild else [])]),
            st.integers(-5, 5),
        )
    raise AssertionError(f"no strategy for field {name}")


SCENARIO_FIELDS = [f for f in BASE.to_dict() if f not in ("name", "notes")]


@st.composite
def scenario_overrides(draw, regime: str, max_fields: int = 4, wild: bool = False):
    names = draw(st.lists(st.sampled_from(SCENARIO_FIELDS), max_size=max_fields, unique=True))
    overrides = {}
    for name in names:
        overrides[name] = draw(_field_value(name, getattr(BASE, name), regime, wild), label=name)
    overrides.setdefault("duration_s", draw(st.floats(0.01, 0.2)))
    # run at the default rates most of the time (a changed plant rate must divide the others)
    return overrides


def _config_from(overrides):
    """The raw core config for overrides (no Python-side Scenario checks)."""
    config = dict(BASE_CONFIG)
    for k, v in overrides.items():
        if k == "controller":
            config["robust_position"] = config["robust_attitude"] = v == "gs-pd"
        elif k == "robust_loops":
            config["robust_position"] = v in ("both", "position")
            config["robust_attitude"] = v in ("both", "attitude")
        else:
            config[k] = v
    return config


# Recorded fields by kind (SimulationResult docstring). Physical state, truth and commands must
# be finite in every sample; features are NaN where not visible; the estimates (and virtual
# features) are NaN where the supervisor is not tracking (tracking_mode != 0).
TRAILING = {
    "t": (),
    "radius_px": (),
    "height_error": (),
    "thrust": (),
    "switching_outer": (),
    "switching_inner": (),
    "tracking_mode": (),
    "features_rejected": (),
    "height_rejected": (),
    "frame_dropped": (),
    "centroid_px": (2,),
    "rotor_speeds": (4,),
    "view_scale": (),
}
FEATURE_FIELDS = ("features_px", "virtual_features_px")
GROUND_FIELDS = ("ground_velocity_est",)  # NaN in any sample without ground features
ESTIMATE_FIELDS = ("centroid_px", "radius_px", "rel_position_est", "rel_velocity_est")
BOOL_FIELDS = ("switching_outer", "switching_inner", "height_rejected", "frame_dropped")
INT_FIELDS = ("tracking_mode", "features_rejected")


def result_as_raw(result) -> dict:
    raw = {name: getattr(result, name) for name in ARRAY_FIELDS}
    raw.update(status=result.status, message=result.message, desired_height=result.desired_height)
    raw["events"] = getattr(result, "events", [])
    return raw


def _first_rows(mask, T):
    if T == 0:
        return np.zeros(0, dtype=int)
    return np.nonzero(mask.reshape(T, -1).any(axis=1))[0][:3]


def check_simulation(raw: dict, n_features: int, duration: float, plant_rate: float, record_rate: float):
    """raw: the dict of _core.simulate (or the fields of a SimulationResult)."""
    status = raw["status"]
    assert status in KNOWN_STATUSES, f"unknown status {status!r}"
    message = raw["message"]
    assert isinstance(message, str) and message.strip()
    t = raw["t"]
    T = len(t)
    mode = raw.get("tracking_mode")
    if mode is not None:
        assert mode.dtype == np.uint8 and np.all(mode <= 2), f"tracking_mode {np.unique(mode)}"
    for name in ARRAY_FIELDS:
        a = raw[name]
        assert isinstance(a, np.ndarray), name
        trailing = (n_features, 2) if name in FEATURE_FIELDS else TRAILING.get(name, (3,))
        assert a.shape == (T, *trailing), f"{name}: shape {a.shape}"
        if name in BOOL_FIELDS:
            assert a.dtype == np.bool_, f"{name}: dtype {a.dtype}"
            continue
        if name in INT_FIELDS:
            assert np.issubdtype(a.dtype, np.integer), f"{name}: dtype {a.dtype}"
            continue
        assert a.dtype == np.float64, f"{name}: dtype {a.dtype}"
        where = f"(status {status!r}, {message!r})"
        assert not np.any(np.isinf(a)), (
            f"recorded {name} has inf {where} at t = {t[_first_rows(np.isinf(a), T)]}"
        )
        nan = np.isnan(a)
        if name in GROUND_FIELDS:
            continue
        if name in FEATURE_FIELDS:
            assert np.array_equal(nan[..., 0], nan[..., 1]), f"{name}: half-NaN pixel"
            continue
        if name in ESTIMATE_FIELDS and mode is not None:
            rows = nan.reshape(T, -1) if T else np.zeros((0, 1), dtype=bool)
            assert rows[mode != 0].all(), f"{name} is not NaN while not tracking"
            tracked = np.nonzero((mode == 0) & ~rows.any(axis=1))[0]
            if len(tracked):  # tracking (after the first tracked frame): finite
                after = (np.arange(T) >= tracked[0]) & (mode == 0)
                assert not rows[after].any(), (
                    f"{name}: NaN while tracking {where} at t = {t[after & rows.any(axis=1)][:3]}"
                )
            continue
        assert not nan.any(), (
            f"recorded {name} is not finite {where} at t = {t[_first_rows(nan, T)]}: {a[_first_rows(nan, T)]!r}"
        )
    nan_f = np.isnan(raw["features_px"])
    nan_v = np.isnan(raw["virtual_features_px"])
    assert np.all(nan_v[nan_f]), "a feature that is not visible has a virtual feature"
    if mode is not None:
        assert nan_v[mode != 0].all(), "virtual features while not tracking"
    for ev in raw.get("events", []):
        assert isinstance(ev["kind"], str) and ev["kind"]
        assert math.isfinite(ev["t"]) and (not T or 0.0 <= ev["t"] <= t[-1] + 1.0 / plant_rate)
    if T:
        assert t[0] == 0.0
        assert np.all(np.diff(t) > 0)
    dh = raw["desired_height"]
    assert isinstance(dh, float) and math.isfinite(dh) and dh >= 0, f"desired_height {dh}"
    if T:
        # the run is a whole number of plant steps: round(duration * plant_rate)
        assert t[-1] <= duration + 0.5 / plant_rate + 1e-9
    if status == "ok":
        assert message == "ok"
        assert T >= 1
        assert t[-1] >= duration - 1.0 / record_rate - 0.5 / plant_rate - 1e-9, "ok but stopped early"


@REGIMES
@settings(PROPS, max_examples=150)
@given(data=st.data())
def test_simulate_scenario_from_random_fields(regime, data):
    overrides = data.draw(scenario_overrides(regime), label="overrides")
    ok, scenario = attempt(lambda: presets.hover(**overrides))
    if not ok:
        # The core must agree that the config is invalid (or the Python layer rejected a
        # value the core never sees, e.g. an unknown controller name).
        if not {"controller", "robust_loops"} & set(overrides):
            attempt(_core.validate_config, _config_from(overrides))
        return
    ok, result = attempt(ut.simulate, scenario)
    assert ok, f"a validated Scenario must simulate, got {result!r}"
    raw = result_as_raw(result)
    check_simulation(
        raw, len(scenario.target_points), scenario.duration_s, scenario.plant_rate_hz, scenario.record_rate_hz
    )


def _timing(config):
    return tuple(
        float(config.get(k, BASE_CONFIG[k])) for k in ("duration_s", "plant_rate_hz", "record_rate_hz")
    )


@st.composite
def raw_configs(draw, regime):
    """Config dicts for the core: random field values, unknown keys, non-string keys."""
    overrides = draw(scenario_overrides(regime))
    config = _config_from({k: v for k, v in overrides.items() if k not in ("controller", "robust_loops")})
    if draw(st.booleans()):
        config = {k: config[k] for k in draw(st.lists(st.sampled_from(sorted(config)), unique=True))}
        config.setdefault("duration_s", 0.05)
    extra = draw(
        st.sampled_from(
            [None, None, None, ("foo", 1.0), (1, 2.0), ("robust_position", 1), ("robust_attitude", "yes")]
        )
    )
    if extra is not None:
        config[extra[0]] = extra[1]
    return config


@REGIMES
@settings(PROPS, max_examples=100)
@given(data=st.data())
def test_core_simulate_raw_config(regime, data):
    config = data.draw(raw_configs(regime), label="config")
    stream = data.draw(
        st.one_of(st.integers(0, 2**64 - 1), st.sampled_from([-1, 2**64, 1.5, None])), label="stream"
    )
    ok, _ = attempt(_core.validate_config, config)
    ok_sim, raw = attempt(_core.simulate, config, stream)
    if ok_sim:
        assert ok, "simulate accepted a config validate_config rejects"
        n = len(np.asarray(config.get("target_points", BASE.target_points)))
        check_simulation(raw, n, *_timing(config))
    elif ok and isinstance(stream, int) and 0 <= stream < 2**64:
        raise AssertionError(f"validate_config accepted the config but simulate raised {raw!r}")


@REGIMES
@settings(PROPS, max_examples=40)
@given(data=st.data())
def test_core_simulate_batch(regime, data):
    configs = data.draw(st.lists(raw_configs(regime), min_size=0, max_size=3), label="configs")
    threads = data.draw(st.sampled_from([0, 1, 2, 3]), label="threads")
    streams = data.draw(
        st.one_of(
            st.none(),
            st.lists(st.integers(0, 2**64 - 1), min_size=len(configs), max_size=len(configs)),
        ),  # out-of-range streams: test_simulate_batch_bad_streams
        label="streams",
    )
    ok, out = attempt(_core.simulate_batch, configs, threads, streams)
    if ok:
        assert len(out) == len(configs)
        for cfg, raw in zip(configs, out):
            n = len(np.asarray(cfg.get("target_points", BASE.target_points)))
            check_simulation(raw, n, *_timing(cfg))


# --- controller -----------------------------------------------------------------------------


@st.composite
def controllers(draw, regime):
    overrides = draw(scenario_overrides(regime, max_fields=2))
    overrides.pop("duration_s", None)
    ok, ctl = attempt(_core.Controller, _config_from(overrides))
    if not ok:
        ctl = _core.Controller(BASE_CONFIG)
    return ctl


@REGIMES
@PROPS
@given(data=st.data())
def test_controller_constructor(regime, data):
    config = data.draw(st.one_of(raw_configs(regime), NON_NUMERIC), label="config")
    attempt(_core.Controller, config)


def check_command(d, what):
    finite_float(d["thrust"], f"{what}.thrust")
    assert d["thrust"] >= 0
    finite_array(d["attitude_cmd"], (3,), f"{what}.attitude_cmd")
    finite_array(d["force"], (3,), f"{what}.force")
    finite_array(d["s"], (3,), f"{what}.s")
    assert isinstance(d["inside_boundary"], bool) and isinstance(d["limited"], bool)


@REGIMES
@PROPS
@given(data=st.data())
def test_controller_position_step(regime, data):
    ctl = data.draw(controllers(regime), label="controller")
    dxi = data.draw(vectors(3, regime, -20.0, 20.0), label="delta_xi")
    dv = data.draw(vectors(3, regime, -20.0, 20.0), label="delta_v")
    ok, d = attempt(ctl.position_step, dxi, dv)
    if ok:
        check_command(d, "position_step")


@REGIMES
@PROPS
@given(data=st.data())
def test_controller_attitude_step(regime, data):
    ctl = data.draw(controllers(regime), label="controller")
    rpy = data.draw(rpys(regime, tilt=1.2), label="rpy")
    omega = data.draw(vectors(3, regime, -50.0, 50.0), label="body_rates")
    cmd = data.draw(rpys(regime, tilt=1.2), label="rpy_cmd")
    ok, d = attempt(ctl.attitude_step, rpy, omega, cmd)
    if ok:
        finite_array(d["torque"], (3,), "torque")
        finite_array(d["s"], (3,), "s")
        assert isinstance(d["inside_boundary"], bool)


@REGIMES
@PROPS
@given(data=st.data())
def test_controller_outer_step(regime, data):
    ctl = data.draw(controllers(regime), label="controller")
    a = data.draw(
        scene_args(regime, {**image_args(regime), "height": ("height", scalar_args(regime, *HEIGHTS))})
    )
    px, flow, rpy, omega, h = (a[k] for k in ("features_px", "flow_px", "rpy", "body_rates", "height"))
    ok, d = attempt(ctl.outer_step, px, flow, rpy, omega, h)
    if ok:
        check_command(d, "outer_step")
        finite_array(d["delta_xi"], (3,), "delta_xi")
        finite_array(d["delta_v"], (3,), "delta_v")
        finite_float(d["desired_height_m"], "desired_height_m")


# --- gain tools -----------------------------------------------------------------------------

BOUND_KEYS = [
    "mass_error_kg",
    "max_force_N",
    "max_torque_Nm",
    "max_target_accel_mps2",
    "max_position_error_m",
    "max_velocity_error_mps",
    "max_attitude_error_rad",
    "max_rate_rad_s",
]


@REGIMES
@PROPS
@given(data=st.data())
def test_check_gains(regime, data):
    config = data.draw(raw_configs(regime), label="config")
    bound_values = st.one_of(
        num(regime, 0.0, 5.0),
        st.integers(-3, 10**6),
        st.booleans(),
        st.sampled_from([None, "1", 1j, Fraction(1, 3)]),
    )  # values the core cannot convert: test_check_gains_bound_that_does_not_fit
    bounds = data.draw(
        st.dictionaries(
            st.one_of(st.sampled_from(BOUND_KEYS), st.sampled_from(["foo", ""])), bound_values, max_size=3
        ),
        label="bounds",
    )
    ok, r = attempt(_core.check_gains, config, bounds)
    if ok:
        assert isinstance(r["all_satisfied"], bool)
        assert r["conditions"], "no conditions checked"
        for c in r["conditions"]:
            assert isinstance(c["equation"], str) and c["equation"]
            finite_float(c["lhs"], f"check_gains {c['equation']} lhs")
            finite_float(c["rhs"], f"check_gains {c['equation']} rhs")
            assert isinstance(c["satisfied"], bool)
        assert r["all_satisfied"] == all(c["satisfied"] for c in r["conditions"])
        for k, v in r["bounds"].items():
            finite_float(v, f"bounds[{k}]")


@REGIMES
@PROPS
@given(data=st.data())
def test_lyapunov_value(regime, data):
    alpha = data.draw(scalar_args(regime, 0.01, 10.0), label="alpha")
    T = data.draw(st.integers(0, 8), label="T")
    pair = st.one_of(
        _table(regime, T, 3, -10.0, 10.0, num),
        _table(regime, 1, 3, -10.0, 10.0, num).map(lambda a: a[0]),
    )
    dxi = data.draw(
        st.one_of(pair, pair, vectors(3, regime, -10.0, 10.0), points(3, regime, -10.0, 10.0, max_rows=12)),
        label="delta_xi",
    )
    dv = data.draw(
        st.one_of(pair, pair, vectors(3, regime, -10.0, 10.0), points(3, regime, -10.0, 10.0, max_rows=12)),
        label="delta_v",
    )
    ok, V = attempt(ut.lyapunov_value, alpha, dxi, dv)
    if ok:
        xi = np.asarray(dxi, dtype=float)
        T = 1 if xi.ndim == 1 else xi.shape[0]
        finite_array(V, (T,), "lyapunov_value")
        assert np.all(V >= 0), "V = 1/2 e^T A e with A positive definite must be >= 0"


@REGIMES
@PROPS
@given(data=st.data())
def test_gains_from_convergence_rate(regime, data):
    alpha = data.draw(scalar_args(regime, 0.01, 10.0), label="alpha")
    ok, g = attempt(ut.gains_from_convergence_rate, alpha)
    if ok:
        assert set(g) == {"k_P", "k_D", "k_L"}
        for k, v in g.items():
            finite_float(v, k)
            assert v >= 0  # tiny alpha may underflow to 0


# --- numbers that do not fit a config field (explicit cases) --------------------------------


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("seed", 2**64),
        ("seed", 2**70),
        ("mass_kg", 10**400),
        ("mass_kg", np.complex128(1.0)),
        ("k_P", np.array([1.0, 2.0])),
    ],
    ids=["seed=2**64", "seed=2**70", "mass_kg=10**400", "mass_kg=complex128", "k_P=array2"],
)
@pytest.mark.parametrize("entry", ["validate_config", "Scenario"])
def test_config_numbers_that_do_not_fit(entry, key, value):
    """A config value the core cannot convert must raise ValueError/TypeError naming the
    field, like every other bad value (not pybind11's RuntimeError 'Unable to cast')."""
    if entry == "validate_config":
        call = lambda: _core.validate_config({key: value})  # noqa: E731
    else:
        call = lambda: presets.hover(**{key: value})  # noqa: E731
    ok, exc = attempt(call)
    assert not ok
    assert key in str(exc), f"message does not name {key!r}: {exc}"


@pytest.mark.parametrize("streams", [[2**64], [-1], [1.5]], ids=["2**64", "-1", "1.5"])
def test_simulate_batch_bad_streams(streams):
    """_core.simulate_batch validates its streams like simulate(config, stream) does."""
    ok, _ = attempt(_core.simulate_batch, [{"duration_s": 0.01}], 1, streams)
    assert not ok


def test_python_simulate_batch_stream_beyond_uint64():
    ok, _ = attempt(ut.simulate_batch, [presets.hover(duration_s=0.01)], 1, [2**64])
    assert not ok


@pytest.mark.parametrize(
    "value", [np.array([0.1, 0.2]), 10**400, np.complex128(0.5)], ids=["array2", "10**400", "complex128"]
)
def test_check_gains_bound_that_does_not_fit(value):
    ok, exc = attempt(_core.check_gains, BASE_CONFIG, {"max_force_N": value})
    assert not ok
    assert "max_force_N" in str(exc)


# --- explicit regressions found by the properties above -------------------------------------


@pytest.mark.parametrize(
    "overrides",
    [
        {"K_eps_N": (1e300, 1e300, 1e300)},
        {"min_vertical_N": 1e300},
        {"sigma": 1e-300},
        {"gyro_std_rad_s": 1e300},
        {"height_mode": "constant", "height_setpoint_m": 1e300},
    ],
    ids=["K_eps_N=1e300", "min_vertical_N=1e300", "sigma=1e-300", "gyro_std=1e300", "setpoint=1e300"],
)
def test_simulate_never_records_non_finite_commands(overrides):
    """docs/model.md §2: a non-finite number stops the run with a clear status, never NaN/inf in the output.
    These validated scenarios stop with "diverged", but the last recorded sample holds the
    non-finite command that made them diverge."""
    scenario = presets.hover(duration_s=0.2, **overrides)
    result = ut.simulate(scenario)
    raw = result_as_raw(result)
    check_simulation(raw, len(scenario.target_points), 0.2, scenario.plant_rate_hz, scenario.record_rate_hz)


@pytest.mark.parametrize(
    ("call", "what"),
    [
        pytest.param(
            lambda: ut.lyapunov_value(1.0, (0.0, 0.0, math.nan), (0.0, 0.0, 0.0)),
            "NaN delta_xi",
            id="NaN delta_xi",
        ),
        pytest.param(
            lambda: ut.lyapunov_value(1.0, (0.0, 0.0, 0.0), (math.inf, 0.0, 0.0)),
            "inf delta_v",
            id="inf delta_v",
        ),
        pytest.param(
            lambda: ut.lyapunov_value(1e103, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
            "alpha = 1e103",
            id="alpha = 1e103",
        ),
        pytest.param(
            lambda: ut.gains_from_convergence_rate(1e103)["k_L"],
            "k_L for alpha = 1e103",
            id="k_L for alpha = 1e103",
        ),
        pytest.param(
            lambda: (
                ut.estimate_relative_velocity(
                    [[10, 0], [0, 10], [-10, -10]], [[1e308, 1e308], [-1e308, 1], [1, 1]], 2.0, 0.0, 1e308
                ).delta_v
            ),
            "delta_v",
            id="delta_v",
        ),
        pytest.param(lambda: ut.project([[1.0, 0.0, 1e-310]]), "project", id="project"),
        pytest.param(
            lambda: (
                ut.observe(
                    [[0.0, 0.0, 0.0]], (1.0, 0.0, -2.0), (0.0, 0.0, 0.0), body_rates=(1e308, 1e308, 1e308)
                ).px_rate
            ),
            "px_rate",
            id="px_rate",
        ),
        pytest.param(
            lambda: ut.reprojection_jacobians([1e300, 1e300], (0.0, 0.0, 0.0))[2], "J_v_rp", id="J_v_rp"
        ),
        pytest.param(
            lambda: ut.euler_rates((0.0, 1.5707, 0.0), (1e308, 1e308, 1e308)), "euler_rates", id="euler_rates"
        ),
        pytest.param(lambda: ut.interaction_matrix([[1.0, 1.0]], 1e-310)[0], "L_v", id="L_v"),
        pytest.param(
            lambda: ut.Controller(BASE_CONFIG).attitude_step((0, 0, 0), (1e200, 1e200, 1e200), (0, 0, 0))[
                "torque"
            ],
            "torque",
            id="torque",
        ),
        pytest.param(
            lambda: ut.Controller(BASE_CONFIG).position_step((0, 0, 0), (1.0, 1.0, 1e200))["thrust"],
            "thrust",
            id="thrust",
        ),
    ],
)
def test_success_never_returns_non_finite(call, what):
    """Minimal repros of non-finite outputs on success (each either raises ValueError or
    returns finite numbers)."""
    ok, out = attempt(call)
    if ok:
        assert np.all(np.isfinite(out)), f"{what}: {out!r}"


# --- huge and tiny magnitudes in an otherwise consistent call -------------------------------
# The generic properties above rarely combine a valid call with one extreme argument; here
# every example takes a consistent scene and scales the entries of exactly one argument by
# huge / tiny factors (1e300, 1e-310, ...). The property is unchanged: ValueError/TypeError,
# or finite outputs.

EXTREME_SCALES = [1.0, 1e300, -1e300, 1e-300, 1e-310, 1e154, 1e200, 1e305, 1e308, 5e-324]


def _walk_finite(out, what):
    """Every number reachable from a successful result must be finite (observe: NaN allowed
    exactly where not visible)."""
    if isinstance(out, ut.ImageMeasurement):
        vis = out.visible
        assert np.all(np.isfinite(out.px[vis])) and np.all(np.isfinite(out.px_rate[vis])), (
            f"{what}: visible px {out.px[vis]!r}, px_rate {out.px_rate[vis]!r}"
        )
        return
    if isinstance(out, ut.Metrology):
        for f in (
            "virtual_px",
            "centroid_px",
            "radius_px",
            "rho_V",
            "delta_xi",
            "desired_height_m",
            "height_error_m",
        ):
            _walk_finite(getattr(out, f), f"{what}.{f}")
        return
    if isinstance(out, ut.VelocityEstimate):
        for f in ("delta_v", "delta_v_V", "singular_values", "condition_number"):
            _walk_finite(getattr(out, f), f"{what}.{f}")
        return
    if isinstance(out, dict):
        for k, v in out.items():
            _walk_finite(v, f"{what}[{k!r}]")
        return
    if isinstance(out, (tuple, list)):
        for i, v in enumerate(out):
            _walk_finite(v, f"{what}[{i}]")
        return
    if isinstance(out, (bool, np.bool_, str)):
        return
    arr = np.asarray(out)
    if arr.dtype == np.bool_:
        return
    assert np.all(np.isfinite(arr)), f"{what}: non-finite output on success: {out!r}"


_CONTROLLER = _core.Controller(BASE_CONFIG)
MAGNITUDE_CALLS = {
    "project": (ut.project, ["points_C"]),
    "pixel_velocity": (ut.pixel_velocity, ["points_C", "velocities_C"]),
    "observe": (ut.observe, ["points_I", "position", "rpy", "velocity", "body_rates"]),
    "rotation_from_euler": (ut.rotation_from_euler, ["rpy"]),
    "euler_rate_matrix": (ut.euler_rate_matrix, ["rpy"]),
    "euler_rates": (ut.euler_rates, ["rpy", "body_rates"]),
    "body_rates_from_euler_rates": (ut.body_rates_from_euler_rates, ["rpy", "body_rates"]),
    "reproject_to_virtual": (ut.reproject_to_virtual, ["px", "rpy"]),
    "reprojection_jacobians": (lambda px, rpy: ut.reprojection_jacobians(px[0], rpy), ["px", "rpy"]),
    "virtual_feature_velocities": (ut.virtual_feature_velocities, ["px", "flow", "rpy", "body_rates"]),
    "measure": (ut.measure, ["px", "rpy", "height"]),
    "measure_virtual": (ut.measure_virtual, ["virtual", "height", "yaw"]),
    "estimate_relative_velocity": (
        ut.estimate_relative_velocity,
        ["virtual", "vrate", "height", "yaw", "yaw_rate"],
    ),
    "estimate_relative_velocity_from_image": (
        ut.estimate_relative_velocity_from_image,
        ["px", "flow", "rpy", "body_rates", "height"],
    ),
    "interaction_matrix": (ut.interaction_matrix, ["virtual", "height"]),
    "outer_step": (_CONTROLLER.outer_step, ["px", "flow", "rpy", "body_rates", "height"]),
    "position_step": (_CONTROLLER.position_step, ["position", "velocity"]),
    "attitude_step": (
        lambda rpy, w: _CONTROLLER.attitude_step(rpy, w, (0.0, 0.0, 0.2)),
        ["rpy", "body_rates"],
    ),
    "lyapunov_value": (lambda xi, v: ut.lyapunov_value(1.0, xi, v), ["position", "velocity"]),
}


@pytest.mark.parametrize("name", sorted(MAGNITUDE_CALLS))
@settings(PROPS, max_examples=30)
@given(data=st.data())
def test_extreme_magnitude_in_one_argument(name, data):
    fn, keys = MAGNITUDE_CALLS[name]
    sc = data.draw(scenes("moderate"), label="scene")
    args = [sc[k] for k in keys]
    i = data.draw(st.integers(0, len(keys) - 1), label="scaled argument")
    a = np.asarray(args[i], dtype=np.float64)
    scale = data.draw(
        st.lists(st.sampled_from(EXTREME_SCALES), min_size=max(a.size, 1), max_size=max(a.size, 1)),
        label="scales",
    )
    scaled_arg = _times(a, np.asarray(scale).reshape(a.shape)) if a.ndim else _times(a, scale[0])
    args[i] = float(scaled_arg) if a.ndim == 0 else scaled_arg
    ok, out = attempt(fn, *args)
    if ok:
        _walk_finite(out, name)


# --- the remaining small bindings -----------------------------------------------------------


def test_small_bindings_and_result_classes():
    n = _core.hardware_threads()
    assert isinstance(n, int) and n >= 1
    fields = _core.scenario_fields()
    assert all(isinstance(f, str) and f for f in fields)
    assert set(fields) == set(BASE_CONFIG)
    for bad in (None, 1, "x", [1, 2]):
        assert not attempt(_core.validate_config, bad)[0]
        assert not attempt(_core.simulate, bad)[0]
        assert not attempt(_core.check_gains, bad)[0]
    # result types are produced by the core only
    for cls in (ut.ImageMeasurement, ut.Metrology, ut.VelocityEstimate):
        assert not attempt(cls)[0]
    assert issubclass(ut.RankDeficientError, ValueError)
    ok, err = attempt(ut.estimate_relative_velocity, [[10.0, 0.0]] * 3, [[1.0, 1.0]] * 3, 2.0, 0.0, 0.0)
    assert not ok and isinstance(err, ut.RankDeficientError)
    assert err.rank < 3 and np.asarray(err.singular_values).shape == (3,)


@pytest.mark.parametrize(
    "overrides",
    [
        {"target_points": np.array([[0.2 + 1j, 0.25, 0.0], [-0.2, 0.25, 0.0], [-0.2, -0.25, 0.0]])},
        {"initial_position": np.array([1.0 + 2j, 0.8, -4.0])},
    ],
    ids=["target_points", "initial_position"],
)
def test_scenario_rejects_complex_values(overrides):
    """Complex numbers are not coordinates: Scenario must raise ValueError/TypeError, not drop
    the imaginary part (NumPy's ComplexWarning; an exception under filterwarnings=error)."""
    ok, _ = attempt(lambda: presets.hover(**overrides))
    assert not ok
