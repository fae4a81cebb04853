"""The foot IK's written-out sums against numpy's reductions: bitwise."""

import numpy as np

from anima_app.anim import fastmath as fm
from anima_app.anim import foot_ik as fik


def _rotations(rng, n):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return fm.quat_to_matrix(q)


def test_written_out_sums_are_the_reductions_bitwise():
    rng = np.random.default_rng(8)
    for shape in ((64, 3), (2, 64, 3), (7, 3)):
        x = rng.normal(size=shape) * 10.0 ** rng.uniform(-4, 4, size=shape)
        y = rng.normal(size=shape)
        assert np.array_equal(fik._dot3(x, y), np.add.reduce(x * y, axis=-1))
        assert np.array_equal(fm.dot(x, y), np.add.reduce(x * y, axis=-1))
        assert np.array_equal(fm.normalize(x), x / np.maximum(np.sqrt(np.add.reduce(x * x, axis=-1, keepdims=True)),
                                                                1e-12))
    d = rng.normal(size=(64, 2)) * 10.0 ** rng.uniform(-4, 4, size=(64, 2))
    assert np.array_equal(fik._sq2(d), np.add.reduce(d * d, axis=1))
    v = rng.normal(size=64)
    v[3] = np.nan
    assert np.array_equal(fik._pair_min(v), np.minimum.reduce(v.reshape(-1, 2), axis=1), equal_nan=True)
    assert np.array_equal(fik._pair_max(v), np.maximum.reduce(v.reshape(-1, 2), axis=1), equal_nan=True)
    b = rng.uniform(size=64) > 0.3
    assert fik._all(b) == b.all() and fik._all(np.ones(5, bool)) and not fik._all(np.zeros(5, bool))


def test_matrix_to_quat_norm_is_the_reduction():
    rng = np.random.default_rng(9)
    m = _rotations(rng, 500)
    flat = m.reshape(-1, 9)
    aug = np.concatenate((flat, np.ones((500, 1))), axis=1)
    cand = aug @ fm._M2Q
    k = np.argmax(cand[:, fm._DIAG], axis=1)
    q = cand.reshape(500, 4, 4)[np.arange(500), k]
    q *= (np.where(q[:, 3] < 0.0, -1.0, 1.0) / np.sqrt(np.add.reduce(q * q, axis=1)))[:, None]
    assert np.array_equal(fm.matrix_to_quat(m), q)


def test_tilt_quat_on_a_few_rows_is_the_batched_rows():
    """The mid-foot box's quaternion is made only for the rows cast: the same as all rows'."""
    rng = np.random.default_rng(10)
    F = 64
    yaw = rng.uniform(-3.1, 3.1, F)
    h = np.zeros((F, 3))
    h[:, 0], h[:, 2] = np.sin(yaw), np.cos(yaw)
    ang = rng.normal(size=(F, 2)) * 0.3
    full = fik._tilt_quat(h, ang[:, 0], ang[:, 1], yaw)
    for k in (1, 3, 8, 9, 31):
        ix = np.sort(rng.choice(F, k, replace=False))
        assert np.array_equal(fik._tilt_quat(h[ix], ang[ix, 0], ang[ix, 1], yaw[ix]), full[ix])


def test_product_with_a_transposed_copy_is_the_product_with_the_view():
    """The foot IK multiplies by transposed copies (faster than by a transposed view): the same bits."""
    rng = np.random.default_rng(11)
    for F in (2, 18, 64, 200):
        r = rng.normal(size=(F, 3, 3))
        G = rng.normal(size=(F, 4, 4, 4))  # strided rotations, as the leg joints' model matrices
        P = rng.normal(size=(F, 4, 3))
        for a in (G[:, 2, :3, :3], r[::-1]):
            at = a.transpose(0, 2, 1)
            assert np.array_equal(r @ at.copy(), r @ at)
            assert np.array_equal(P @ at.copy(), P @ at)
