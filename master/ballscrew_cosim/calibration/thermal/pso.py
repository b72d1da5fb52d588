"""Particle swarm optimisation with particle refresh, in ask/tell form (thesis §4.4)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

DEFAULT_INERTIA = 0.7298
DEFAULT_COGNITIVE = 1.49618
DEFAULT_SOCIAL = 1.49618
DEFAULT_MAX_VELOCITY = 0.2
DEFAULT_REFRESH_AFTER = 10
MAX_ITERATIONS = 100_000
"""Most iterations a calibration file may ask for (and a checkpoint may hold)."""


def swarm_size(dimensions: int) -> int:
    """Swarm size of thesis Eq. 51 (Cazzaniga et al. 2015): n = ceil(10 + 4 sqrt(D)).

    Parameters
    ----------
    dimensions
        D, the number of parameters to optimise (>= 1).

    Returns
    -------
    int
        n, the number of particles.
    """
    if dimensions < 1:
        raise ValueError("dimensions must be >= 1")
    return math.ceil(10 + 4 * math.sqrt(dimensions) - 1e-12)


@dataclass(frozen=True)
class PsoOptions:
    """Coefficients of the swarm (see :class:`ParticleSwarm` for sources)."""

    particles: int
    inertia: float = DEFAULT_INERTIA
    cognitive: float = DEFAULT_COGNITIVE
    social: float = DEFAULT_SOCIAL
    max_velocity: float = DEFAULT_MAX_VELOCITY
    refresh_after: int | None = DEFAULT_REFRESH_AFTER


@dataclass
class SwarmState:
    """Everything the swarm needs to continue: a checkpoint is exactly this.

    Attributes
    ----------
    iteration
        Completed iterations (each evaluates the whole swarm once).
    x, v
        Positions to evaluate next and velocities, shape (n, D), unit cube.
    pbest_x, pbest_f
        Personal best positions and costs (inf = none yet).
    gbest_x, gbest_f
        Global best.
    stall
        Iterations since each particle's personal best last improved.
    rng_state
        ``Generator.bit_generator.state`` (plain dict; JSON-able).
    history
        Global best cost after each iteration.
    refreshed
        Total particle refreshes.
    """

    iteration: int
    x: np.ndarray
    v: np.ndarray
    pbest_x: np.ndarray
    pbest_f: np.ndarray
    gbest_x: np.ndarray
    gbest_f: float
    stall: np.ndarray
    rng_state: dict
    history: list[float] = field(default_factory=list)
    refreshed: int = 0

    def to_dict(self) -> dict:
        return {"iteration": self.iteration, "x": self.x.tolist(), "v": self.v.tolist(),
                "pbest_x": self.pbest_x.tolist(), "pbest_f": [_enc(f) for f in self.pbest_f],
                "gbest_x": self.gbest_x.tolist(), "gbest_f": _enc(self.gbest_f),
                "stall": self.stall.tolist(), "rng_state": self.rng_state,
                "history": [_enc(f) for f in self.history], "refreshed": self.refreshed}

    @classmethod
    def from_dict(cls, d: dict) -> SwarmState:
        return cls(iteration=int(d["iteration"]), x=np.array(d["x"], float), v=np.array(d["v"], float),
                   pbest_x=np.array(d["pbest_x"], float), pbest_f=np.array([_dec(f) for f in d["pbest_f"]]),
                   gbest_x=np.array(d["gbest_x"], float), gbest_f=_dec(d["gbest_f"]),
                   stall=np.array(d["stall"], int), rng_state=d["rng_state"],
                   history=[_dec(f) for f in d["history"]], refreshed=int(d["refreshed"]))


def _enc(f: float) -> float | str:
    return float(f) if math.isfinite(f) else "inf"


def _dec(f: float | str) -> float:
    return float("inf") if f == "inf" else float(f)


class ParticleSwarm:
    """Synchronous PSO on [0, 1]^D in ask/tell form.

    Parameters
    ----------
    dimensions
        D.
    options
        Coefficients.
    seed
        Seed of the PCG64 generator.
    start
        Optional positions (k, D) in the unit cube for the first k particles (e.g. the literature
        values); the rest start uniformly at random.

    Notes
    -----
    Why not a library: pyswarms (last release 2021) is unmaintained; nevergrad, mealpy and pymoo offer
    PSO but none implements the particle refresh of Kawakami and Meng (2009) that the thesis used, and
    their optimiser state is not a small plain object we can checkpoint atomically and resume bit for
    bit. The algorithm is 60 lines, so it is written here.

    The algorithm:
    Kennedy and Eberhart (1995) in the inertia-weight form of Shi and Eberhart (1998), on the unit
    cube [0, 1]^D (the parameter space maps bounds, linear or logarithmic, onto it):

        v <- w v + c1 r1 (p_best - x) + c2 r2 (g_best - x),   r1, r2 ~ U(0, 1) per component
        v <- clip(v, -v_max, v_max)
        x <- x + v; a component leaving [0, 1] is put on the wall and its velocity set to 0

    Coefficients (defaults): w = 0.7298, c1 = c2 = 1.49618 (Eberhart and Shi 2000; the constriction
    factor of Clerc and Kennedy 2002 written as an inertia weight, a convergent choice), v_max = 0.2
    (a fifth of each parameter's range per iteration). Swarm size n = ceil(10 + 4 sqrt(D)), Eq. 51
    (Cazzaniga et al. 2015).

    Particle refresh (Kawakami and Meng 2009): a particle whose personal best has not improved for
    ``refresh_after`` iterations is stagnant; it is re-initialised at a uniformly random position
    with a random velocity and forgets its personal best (it keeps exploring instead of orbiting a
    local minimum). The particle holding the global best is never refreshed, so the best never gets
    lost.

    Determinism: the swarm is updated only after all costs of an iteration are known (synchronous
    PSO), with one ``numpy.random.Generator`` (PCG64) drawn in a fixed order; so the result depends
    on the seed and the costs only, never on the order in which distributed evaluations finish.
    """

    def __init__(self, dimensions: int, options: PsoOptions, seed: int, start: np.ndarray | None = None) -> None:
        self.dimensions = dimensions
        self.options = options
        rng = np.random.Generator(np.random.PCG64(seed))
        n, d, vmax = options.particles, dimensions, options.max_velocity
        x = rng.random((n, d))
        v = rng.uniform(-vmax, vmax, (n, d))
        if start is not None:
            s = np.atleast_2d(np.asarray(start, dtype=float))
            if s.shape[1] != d or s.shape[0] > n or np.any((s < 0) | (s > 1)):
                raise ValueError("start must be (k <= particles, D) inside the unit cube")
            x[: len(s)] = s
        self._rng = rng
        self.state = SwarmState(iteration=0, x=x, v=v, pbest_x=x.copy(), pbest_f=np.full(n, np.inf),
                                gbest_x=x[0].copy(), gbest_f=float("inf"), stall=np.zeros(n, int),
                                rng_state=rng.bit_generator.state)

    @classmethod
    def from_state(cls, dimensions: int, options: PsoOptions, state: SwarmState) -> ParticleSwarm:
        """Continue a swarm from a checkpointed state."""
        self = cls.__new__(cls)
        self.dimensions, self.options, self.state = dimensions, options, state
        self._rng = np.random.Generator(np.random.PCG64())
        self._rng.bit_generator.state = state.rng_state
        return self

    def ask(self) -> np.ndarray:
        """Positions to evaluate in this iteration, shape (n, D) in the unit cube (a copy)."""
        return self.state.x.copy()

    def tell(self, costs: np.ndarray) -> None:
        """Costs of the positions of :meth:`ask`; update bests, refresh, move the swarm.

        Parameters
        ----------
        costs
            Shape (n,); non-finite costs count as +inf (never a best).
        """
        s, o = self.state, self.options
        f = np.asarray(costs, dtype=float)
        f = np.where(np.isfinite(f), f, np.inf)
        improved = f < s.pbest_f
        s.pbest_x[improved] = s.x[improved]
        s.pbest_f[improved] = f[improved]
        s.stall = np.where(improved, 0, s.stall + 1)
        best = int(np.argmin(s.pbest_f))
        if s.pbest_f[best] < s.gbest_f:
            s.gbest_f = float(s.pbest_f[best])
            s.gbest_x = s.pbest_x[best].copy()
        s.history.append(s.gbest_f)

        rng = self._rng
        n, d = s.x.shape
        r1 = rng.random((n, d))
        r2 = rng.random((n, d))
        v = o.inertia * s.v + o.cognitive * r1 * (s.pbest_x - s.x) + o.social * r2 * (s.gbest_x - s.x)
        v = np.clip(v, -o.max_velocity, o.max_velocity)
        x = s.x + v
        wall = (x < 0.0) | (x > 1.0)
        x = np.clip(x, 0.0, 1.0)
        v[wall] = 0.0
        if o.refresh_after is not None:
            owner = np.flatnonzero(np.all(s.pbest_x == s.gbest_x, axis=1) & (s.pbest_f == s.gbest_f))
            stagnant = np.flatnonzero(s.stall >= o.refresh_after)
            stagnant = np.setdiff1d(stagnant, owner)
            if stagnant.size:
                x[stagnant] = rng.random((stagnant.size, d))
                v[stagnant] = rng.uniform(-o.max_velocity, o.max_velocity, (stagnant.size, d))
                s.pbest_f[stagnant] = np.inf
                s.stall[stagnant] = 0
                s.refreshed += int(stagnant.size)
        s.x, s.v = x, v
        s.iteration += 1
        s.rng_state = rng.bit_generator.state

    def minimise(self, function, iterations: int) -> SwarmState:
        """Serial convenience loop: ``function(X (n, D)) -> costs (n,)`` for ``iterations`` iterations."""
        for _ in range(iterations - self.state.iteration):
            self.tell(function(self.ask()))
        return self.state


class BoxMapping:
    """Bounds of the parameters onto the PSO's unit cube, linearly or logarithmically per parameter.

    Parameters
    ----------
    lower, upper
        Bounds, shape (D,), lower < upper (and > 0 where logarithmic).
    log
        Per parameter: map log(value) linearly (for ranges over decades such as heat transfer
        coefficients 10..10000 W/m^2K).
    """

    def __init__(self, lower: np.ndarray, upper: np.ndarray, log: np.ndarray) -> None:
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.log = np.asarray(log, dtype=bool)
        if np.any(self.lower >= self.upper) or np.any(self.log & (self.lower <= 0)):
            raise ValueError("bounds must satisfy 0 < lower < upper (lower > 0 for log scale)")
        self._lo = np.where(self.log, np.log(np.where(self.log, self.lower, 1.0)), self.lower)
        self._hi = np.where(self.log, np.log(np.where(self.log, self.upper, 1.0)), self.upper)

    def to_unit(self, values: np.ndarray) -> np.ndarray:
        v = np.asarray(values, dtype=float)
        g = np.where(self.log, np.log(np.where(self.log, v, 1.0)), v)
        return (g - self._lo) / (self._hi - self._lo)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        g = self._lo + np.asarray(u, dtype=float) * (self._hi - self._lo)
        return np.where(self.log, np.exp(g), g)
