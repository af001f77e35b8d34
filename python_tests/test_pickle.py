"""Everything a sweep takes or returns pickles (issue 13): SimResult, BoundResult,
EnvelopeResult and Params come back equal field by field (arrays bit for bit, every
protocol); controller and filter objects refuse with a TypeError saying what to send
instead. The round trip is checked against the original object's attributes and, for
SimResult, against what the restored object writes (save_csv reads the Rust log, not
the arrays), so a state that restored the arrays but not the log would fail."""

import concurrent.futures
import copy
import multiprocessing
import pickle

import numpy as np
import pytest

import quadrs

PROTOCOLS = range(pickle.HIGHEST_PROTOCOL + 1)


def same(a, b, where=""):
    """Equal, with numpy arrays equal bit for bit (dtype, shape and every byte)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        assert isinstance(a, np.ndarray) and isinstance(b, np.ndarray), where
        assert a.dtype == b.dtype and a.shape == b.shape, where
        assert a.tobytes() == b.tobytes(), where
    elif isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for k in a:
            same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, (list, tuple)):
        assert type(a) is type(b) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert np.float64(a).tobytes() == np.float64(b).tobytes(), where
    else:
        assert a == b, where


def public_fields(obj):
    return {n: getattr(obj, n) for n in dir(obj)
            if not n.startswith("_") and not callable(getattr(obj, n))}


def assert_round_trip(obj, protocol):
    back = pickle.loads(pickle.dumps(obj, protocol=protocol))
    assert type(back) is type(obj)
    fields = public_fields(obj)
    assert fields, "nothing compared"
    same(fields, public_fields(back), type(obj).__name__)
    assert len(back) == len(obj)
    assert repr(back) == repr(obj)
    return back


@pytest.fixture(scope="module")
def sims():
    return {
        "lqr": quadrs.simulate("lqr", duration=2.0),
        # a wind estimate, sensor noise and rotor lag
        "andi": quadrs.simulate("andi", duration=2.0, wind="band", sensor_noise=True,
                                motor_tau=0.03, seed=5),
        # lost: the supervision ends the run (`lost` and `diverged` set)
        "lost": quadrs.simulate("open_loop", duration=30.0, x0=[0, 0, 0, 0, 0, 0, 0.5, 0.4,
                                                                 0, 3, 3, 0]),
        "one_step": quadrs.simulate("ndi", duration=0.02),
    }


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_sim_result_round_trip(sims, protocol):
    assert sims["lost"].lost is not None and sims["andi"].wind_est is not None
    for r in sims.values():
        back = assert_round_trip(r, protocol)
        same(back.to_dict(), r.to_dict())


def test_restored_sim_result_holds_the_log(sims, tmp_path):
    """save_csv and save_npz write from the Rust side of the object: the restored log is
    the original one, not only its numpy copies."""
    for name, r in sims.items():
        back = pickle.loads(pickle.dumps(r))
        r.save_csv(tmp_path / "a.csv")
        back.save_csv(tmp_path / "b.csv")
        assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes(), name
        back.save_npz(tmp_path / "b.npz")
        with np.load(tmp_path / "b.npz") as z:
            same(z["x"], r.x)


def test_arrays_are_pickled_as_they_are(sims):
    """The visible arrays are what is pickled (an array changed in place stays changed)."""
    r = quadrs.simulate("lqr", duration=0.1)
    r.x[0, 0] = 123.0
    assert pickle.loads(pickle.dumps(r)).x[0, 0] == 123.0


@pytest.fixture(scope="module")
def bound():
    return quadrs.ultimate_bound("lqr", [0.0, 0.02, 0.05], duration=3.0, settle=1.0)


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_bound_result_round_trip(bound, protocol):
    back = pickle.loads(pickle.dumps(bound, protocol=protocol))
    same(public_fields(back), public_fields(bound))


@pytest.fixture(scope="module")
def envelopes():
    return {
        "lqr": quadrs.envelope("lqr", starts=3, corners=True, duration=6.0, seed=2),
        # every start lost: failures "lost:..." in place
        "open_loop": quadrs.envelope("open_loop", starts=2, corners=False, duration=6.0),
    }


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_envelope_result_round_trip(envelopes, protocol):
    assert any(f is not None for f in envelopes["open_loop"].failure)
    for r in envelopes.values():
        back = assert_round_trip(r, protocol)
        assert back.summary == r.summary and back.rate == r.rate


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_params_round_trip(protocol):
    for p in (quadrs.Params(), quadrs.Params(mass=0.7, drag=0.0, g=1.62, km=1e-9)):
        back = pickle.loads(pickle.dumps(p, protocol=protocol))
        assert back == p and back is not p
        same(back.to_dict(), p.to_dict())
    q = copy.deepcopy(p)
    q.mass = 2.0  # a copy is its own object
    assert p.mass == 0.7


def test_configurations_with_params_pickle():
    """A simulate_many configuration (what a distributed sweep sends) survives a round
    trip and runs to the same result."""
    cfg = dict(controller="lqr", duration=0.5, params=quadrs.Params(mass=0.8),
               x0=np.array([1.0] + [0.0] * 11), seed=3)
    back = pickle.loads(pickle.dumps(cfg))
    a, b = quadrs.simulate_many([cfg, back])
    same(a.x, b.x)


@pytest.mark.parametrize("make", [
    lambda: quadrs.Lqr(), lambda: quadrs.Ndi(), lambda: quadrs.Andi(),
    lambda: quadrs.Mpc(horizon=3), lambda: quadrs.WindUkf(),
], ids=["Lqr", "Ndi", "Andi", "Mpc", "WindUkf"])
def test_controllers_refuse_to_pickle_with_a_clear_error(make):
    obj = make()
    name = type(obj).__name__
    for f in (pickle.dumps, copy.copy, copy.deepcopy):
        with pytest.raises(TypeError, match=f"cannot pickle quadrs.{name}: .*configuration"):
            f(obj)


def test_a_bad_state_is_a_config_error(sims, bound, envelopes):
    for obj in (sims["lqr"], bound, envelopes["lqr"], quadrs.Params()):
        restore, (state,) = obj.__reduce__()
        cls = type(obj)
        with pytest.raises(quadrs.ConfigError, match=f"not a pickled quadrs.{cls.__name__}"):
            restore(("nonsense",))
        with pytest.raises(quadrs.ConfigError, match="format"):
            restore((99,) + state[1:])
        with pytest.raises(quadrs.ConfigError):
            restore(state[:-1])
        with pytest.raises(quadrs.ConfigError):
            restore(state[:1] + (None,) * (len(state) - 1))
    # a field of the wrong length
    restore, (state,) = sims["lqr"].__reduce__()
    arrays = list(state[2])
    arrays[1] = arrays[1][:-1]
    with pytest.raises(quadrs.ConfigError, match="`x` has"):
        restore(state[:2] + (tuple(arrays),) + state[3:])
    # invalid physical parameters are refused like any others
    restore, (state,) = quadrs.Params().__reduce__()
    with pytest.raises(quadrs.ConfigError, match="mass"):
        restore((state[0], [-1.0] + list(state[1][1:])))


def test_results_cross_process_boundaries(sims):
    """concurrent.futures with a spawned process: the functions and their results travel
    by pickle."""
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=ctx) as ex:
        r = ex.submit(quadrs.simulate, "lqr", duration=2.0).result(timeout=60)
        p = ex.submit(quadrs.Params, mass=0.9).result(timeout=60)
    same(r.x, sims["lqr"].x)
    same(r.metrics["mse"], sims["lqr"].metrics["mse"])
    assert p == quadrs.Params(mass=0.9)
