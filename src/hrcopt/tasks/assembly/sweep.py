"""Sweeps over configurations (cubes x durations) and human models (Sec. 5.4.3).

The paper's grid: ratios t_r/t_h in {1, 1.5, 2, 3, 4, 5}, puzzles of 2, 3, 4, 5 cubes, the 65
(I1, I2) models of :func:`hrcopt.tasks.assembly.paper_grid`, 10,000 paired games per point. A user
may give any grid.

Where it runs: in this process (default; a small thread pool, the kernels release the GIL),
on a local Dask cluster (``workers=N``) or on an existing Dask scheduler (``cluster=ADDRESS``).
Each point is seeded from ``numpy.random.SeedSequence`` keyed by (seed, cubes, durations,
point index) (:func:`hrcopt.tasks.assembly.points.point_seed`), so the same seed gives the same numbers
however the work is split. A progress bar (:class:`hrcopt.progress.ProgressBar`) is shown only when stderr is a
terminal.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from hrcopt.errors import InvalidDurationError, InvalidGameError
from hrcopt.progress import ProgressBar
from hrcopt.sim.cluster import ClusterError, dask_map
from hrcopt.tasks.assembly import HumanModel, paper_grid
from hrcopt.sim.engine import check_games
from hrcopt.tasks.assembly.points import PAPER_CUBES, PAPER_RATIOS, exact_batch, point_seed, simulate_point
from hrcopt.sim.result import PointResult
from hrcopt.tasks.assembly import Durations, check_cubes
from hrcopt.tasks.assembly.simulation import COMPILED_ABOVE

__all__ = [
    "PAPER_RATIOS", "PAPER_CUBES", "Configuration", "SweepResult", "ClusterError", "paper_configurations",
    "run_sweep", "run_configuration",
]


def _format_number(x: float) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class Configuration:
    """One simulated configuration: the puzzle size and the agents' durations; ``ratio`` is
    t_r/t_h when the durations come from :meth:`Durations.from_ratio` (None otherwise)."""

    cubes: int
    durations: Durations
    ratio: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "cubes", check_cubes(self.cubes))

    @classmethod
    def from_ratio(cls, cubes: int, ratio: float) -> Configuration:
        try:
            k = float(ratio)
        except (TypeError, ValueError):
            raise InvalidDurationError(f"ratio must be a number > 0, got {ratio!r}") from None
        return cls(cubes, Durations.from_ratio(k), k)

    @property
    def label(self) -> str:
        """'4 cubes, 1:5' (t_h : t_r) or '4 cubes, t_h=15,0,15 t_r=75,0,75'."""
        if self.ratio is not None:
            return f"{self.cubes} cubes, 1:{_format_number(self.ratio)}"
        h = ",".join(_format_number(t) for t in self.durations.human)
        r = ",".join(_format_number(t) for t in self.durations.robot)
        return f"{self.cubes} cubes, t_h={h} t_r={r}"

    @property
    def slug(self) -> str:
        """A file-name stem: 'cubes4_ratio5', 'cubes3_ratio1.5', or 'cubes4_th15-0-15_tr75-0-75'."""
        if self.ratio is not None:
            return f"cubes{self.cubes}_ratio{_format_number(self.ratio)}"
        h = "-".join(_format_number(t) for t in self.durations.human)
        r = "-".join(_format_number(t) for t in self.durations.robot)
        return f"cubes{self.cubes}_th{h}_tr{r}"


def paper_configurations(ratios: Iterable[float] = PAPER_RATIOS, cubes: Iterable[int] = PAPER_CUBES) -> list[Configuration]:
    """The 24 configurations of Sec. 5.4.3 (ratio outer, cubes inner), or a user's grid."""
    configs = [Configuration.from_ratio(c, k) for k in ratios for c in cubes]
    if not configs:
        raise InvalidGameError("the grid of configurations is empty; give at least one ratio and one puzzle size")
    return configs


@dataclass(frozen=True)
class SweepResult:
    """Results per configuration, in the order of the grid; ``games`` None for exact ones."""

    configurations: tuple[Configuration, ...]
    results: dict[Configuration, tuple[PointResult, ...]] = field(default_factory=dict)
    games: int | None = None
    seed: int | None = None
    exact: bool = False

    def __getitem__(self, config: Configuration) -> tuple[PointResult, ...]:
        return self.results[config]

    def find(self, cubes: int, ratio: float) -> tuple[PointResult, ...]:
        for c in self.configurations:
            if c.cubes == cubes and c.ratio is not None and abs(c.ratio - ratio) < 1e-12:
                return self.results[c]
        raise KeyError(f"no configuration with {cubes} cubes and ratio {ratio:g} in this sweep")


def run_configuration(config: Configuration, models: Sequence[HumanModel], games: int | None, seed: int,
                      exact: bool = False, compiled: bool | None = None, estimates: bool = False) -> tuple[PointResult, ...]:
    """All points of one configuration, one after the other (the unit of work sent to a Dask
    worker; in-process, :func:`run_sweep` runs the points on threads). ``compiled``:
    the paper's robots' games by the compiled kernel (a sweep of many configurations) or by
    numpy (one configuration: loading numba would cost more than it saves); None: by size.
    ``estimates``: every Monte Carlo figure with its standard error (:func:`simulate_point`)."""
    if exact:
        n = len(models)
        return tuple(exact_batch([config.cubes] * n, [config.durations] * n, list(models)))
    if compiled is None:
        compiled = games is not None and len(models) * games > COMPILED_ABOVE
    return tuple(_point(config, models, games, seed, k, compiled, estimates) for k in range(len(models)))


def _point(config: Configuration, models: Sequence[HumanModel], games: int, seed: int, k: int, compiled: bool,
           estimates: bool = False) -> PointResult:
    """Point ``k`` of a configuration, seeded by :func:`point_seed`."""
    return simulate_point(config.cubes, config.durations, models[k], games, point_seed(seed, config.cubes, config.durations, k),
                          compiled=compiled, estimates=estimates)


def _run_threads(configs: Sequence[Configuration], models: Sequence[HumanModel], games: int, seed: int, threads: int,
                 done: Callable, bar: ProgressBar, estimates: bool = False) -> None:
    """Every point of every configuration, by the compiled kernel, on one pool of ``threads``
    threads (the kernel releases the GIL): the configurations are handed to ``done`` in order while the
    threads go on with the next ones, and an interrupt cancels what has not started."""
    pool = ThreadPoolExecutor(max_workers=threads)
    try:
        pending = [(config, [pool.submit(_point, config, models, games, seed, k, True, estimates) for k in range(len(models))])
                   for config in configs]
        for config, futures in pending:
            done(config, tuple(f.result() for f in futures))
            bar.advance(config.label)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _default_threads() -> int:
    """One thread more than the CPUs (at most 9): while one holds the interpreter's lock for a
    point's Python part (its seed, generator and result), the others keep every CPU in the
    compiled kernel (on 2 cores, 3 threads made the paper sweep 5 % faster than 2)."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cpus = os.cpu_count() or 1
    return max(1, min(cpus, 8)) + 1


def run_sweep(configurations: Sequence[Configuration] | None = None, models: Sequence[HumanModel] | None = None,
              games: int = 10_000, seed: int = 1, exact: bool = False, workers: int | None = None,
              cluster: str | None = None, threads: int | None = None, progress: bool | None = None,
              timeout: float = 10.0, on_result: Callable[[Configuration, tuple[PointResult, ...]], None] | None = None,
              estimates: bool = False) -> SweepResult:
    """Run every configuration of the grid (default: the paper's 24) over ``models`` (default:
    the 65 of the paper). ``workers``: start a local Dask cluster with that many worker
    processes; ``cluster``: the address of an existing scheduler; neither: in this process with
    ``threads`` threads. ``on_result`` is called in the main process as each configuration ends.
    ``estimates``: every Monte Carlo figure with its standard error and 95 % interval
    (:attr:`PointResult.estimates`; the same figures)."""
    configs = tuple(paper_configurations() if configurations is None else configurations)
    if not configs:
        raise InvalidGameError("the grid of configurations is empty; expected at least one (cubes, ratio)")
    models = tuple(paper_grid() if models is None else models)
    if not models:
        raise InvalidGameError("the grid of human models is empty; expected at least one (I1, I2) point")
    games_used = None if exact else check_games(games)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InvalidGameError(f"seed must be a non-negative integer, got {seed!r}")
    if workers is not None and cluster is not None:
        raise InvalidGameError("give either workers (a local Dask cluster) or cluster (an existing scheduler), not both")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InvalidGameError(f"workers must be an integer >= 1, got {workers!r}")
    results: dict[Configuration, tuple[PointResult, ...]] = {}

    def done(config: Configuration, rows: tuple[PointResult, ...]) -> None:
        results[config] = rows
        if on_result is not None:
            on_result(config, rows)

    with ProgressBar(len(configs), progress) as bar:
        if workers is None and cluster is None:
            n_threads = _default_threads() if threads is None else max(1, int(threads))
            if exact:
                everything = [(c, m) for c in configs for m in models]
                rows = exact_batch([c.cubes for c, _ in everything], [c.durations for c, _ in everything],
                                   [m for _, m in everything])
                for k, config in enumerate(configs):
                    done(config, tuple(rows[k * len(models):(k + 1) * len(models)]))
                    bar.advance(config.label)
            else:
                compiled = len(configs) * len(models) * games_used > COMPILED_ABOVE
                if compiled and n_threads > 1:  # numpy's games hold the GIL: threads would slow them down
                    _run_threads(configs, models, games_used, seed, n_threads, done, bar, estimates)
                else:
                    for config in configs:
                        done(config, run_configuration(config, models, games_used, seed, exact, compiled, estimates))
                        bar.advance(config.label)
        else:
            _run_dask(configs, models, games_used, seed, exact, workers, cluster, timeout, done, bar, estimates)
    ordered = {c: results[c] for c in configs}
    return SweepResult(configs, ordered, games_used, seed, exact)


def _run_dask(configs, models, games, seed, exact, workers, cluster, timeout, done, bar, estimates=False) -> None:
    def finished(config: Configuration, rows: tuple[PointResult, ...]) -> None:
        done(config, rows)
        bar.advance(config.label)

    dask_map(run_configuration, configs, (models, games, seed, exact, True, estimates), workers, cluster, timeout, finished)
