"""Beyond one machine (issue 39, item 5): `simulate_batch` of any loop and every study on
Dask workers (a ``LocalCluster`` of two processes) give the local run's numbers, byte for
byte, with the blocks pickled and their libraries found in the cache by the workers."""

import numpy as np
import pytest

from fismc.cli import main
from fismc.studies.identification import identify, write_identification
from fismc.studies.sampled_data import sampled_data, write_sampled_data
from fismc.studies.sensitivity import sensitivity, write_sensitivity
from fismc.studies.settling import settling, write_settling
from fismc.systems import case, initial_state, simulate, simulate_batch
from fismc.systems.cluster import check_scheduler
from fismc.systems.traced import clip as traced_clip

from .test_traced import LIMIT, _loop, _saturation

distributed = pytest.importorskip("dask.distributed")
pytestmark = pytest.mark.xdist_group("dask")  # one cluster per worker process


@pytest.fixture(scope="module")
def address():
    cluster = distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1)
    yield cluster.scheduler_address
    cluster.close()


def _bytes(responses):
    """Every run's times, outputs and states as raw float64 bytes, and its success."""
    return [b"".join(np.ascontiguousarray(a, dtype=float).tobytes()
                     for a in (r.time, r.outputs, r.states)) + bytes([r.success])
            for r in responses]  # fmt: skip


def test_a_pickled_loop_runs_as_the_original(tmp_path):
    """What a worker gets: the case 5 loop through cloudpickle, fused and generic."""
    cloudpickle = pytest.importorskip("cloudpickle")
    c = case(5, T=2.0)
    again = cloudpickle.loads(cloudpickle.dumps(c.system))
    for fused in (True, False):
        a, b = simulate(c, fused=fused), simulate(again, 2.0, x0=c.x0, fused=fused)
        assert _bytes([a]) == _bytes([b])


@pytest.mark.parametrize("how", [pytest.param("traced", marks=pytest.mark.slow), "python"])
def test_a_batch_of_a_loop_of_ones_own_on_dask_is_the_local_batch(address, how):
    """The saturation loop, traced (fused) and kept in Python (partly fused): 5 runs at
    unequal deltas, on two worker processes, against the local batch."""

    def clip(t, x, u, p):  # fismc's clip traces on every CasADi version
        return traced_clip(u if how == "traced" else np.asarray(u, float), -LIMIT, LIMIT)

    loop = _loop(extra=[_saturation(clip)], horizon=3.0)
    params = [{"delta": d} for d in (0.0, 0.05, 0.1, 0.15, 0.2)]
    local = simulate_batch(loop, 3.0, params=params, x0=initial_state(loop))
    remote = simulate_batch(loop, 3.0, params=params, x0=initial_state(loop), scheduler="dask",
                            address=address)  # fmt: skip
    assert _bytes(local) == _bytes(remote)
    assert len(set(_bytes(remote))) == 5  # the deltas reached the runs
    assert remote[0].blocks["saturation"] == ("traced" if how == "traced" else "python")


@pytest.mark.slow
def test_every_study_on_dask_writes_the_local_bytes(address, tmp_path):
    """Each study, small, here and on the cluster: its CSV files and summary are equal."""
    runs = {
        "sensitivity": lambda out, **where: write_sensitivity(
            sensitivity(5, horizon=5.0, settings=["lag", "C_D"], **where), out),
        "identification": lambda out, **where: write_identification(
            identify(horizon=5.0, velocities=(0.0, 0.5), candidates=("velocity", "lag"), **where),
            out),
        "settling": lambda out, **where: write_settling(
            settling(scales=[1e-3, 1.0], horizon=5.0, **where), out),
        "sampled": lambda out, **where: write_sampled_data(
            sampled_data(periods=[0.05], horizon=6.0, settle=5.0, **where), out),
    }  # fmt: skip
    for name, run in runs.items():
        for where in ("local", "dask"):
            (tmp_path / name / where).mkdir(parents=True)
        local = run(tmp_path / name / "local")
        remote = run(tmp_path / name / "dask", scheduler="dask", address=address)
        local, remote = (paths if isinstance(paths, list) else [paths] for paths in (local, remote))
        compared = [(a, b) for a, b in zip(local, remote, strict=True) if a.suffix != ".png"]
        assert compared, name
        for a, b in compared:
            assert a.read_bytes() == b.read_bytes(), (name, a.name)


def test_a_scheduler_is_named_and_an_address_needs_dask(tmp_path, capsys):
    with pytest.raises(ValueError, match="scheduler must be 'local' or 'dask', got 'ray'"):
        check_scheduler("ray", None)
    with pytest.raises(ValueError, match='address is for scheduler="dask"'):
        simulate_batch(case(5, T=1.0), params=[{}], address="tcp://127.0.0.1:1")
    with pytest.raises(SystemExit) as exit_:
        main(["study", "settling", "--horizon", "5", "-o", str(tmp_path / "s"), "--address",
              "tcp://127.0.0.1:1"])  # fmt: skip
    assert exit_.value.code == 2 and 'address is for scheduler="dask"' in capsys.readouterr().err
    assert not (tmp_path / "s").exists()
