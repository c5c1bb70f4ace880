"""Type stubs of the extension module (see igmn/__init__.py for an overview)."""

from os import PathLike
from typing import Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

Bound = Union[float, Sequence[float]]
Array = npt.ArrayLike

class IgmnError(Exception):
    """Base class of the errors that are not bad input (those raise ValueError)."""

class EmptyModelError(IgmnError):
    """The model has no component yet."""

class NumericalError(IgmnError):
    """A numerical failure (a covariance lost positive definiteness)."""

class CorruptModelError(IgmnError):
    """A model file or byte string is corrupt or of another version."""

class UnknownComponentError(IgmnError):
    """No component has that id."""

class ModelChangedError(IgmnError):
    """The model file changed since this model was loaded from it or saved to it."""

class ModelLockedError(IgmnError):
    """Another process holds the model file's write lock."""

class Igmn:
    """An Incremental Gaussian Mixture Network over named regions."""

    def __init__(
        self,
        regions: Sequence[Tuple[str, int, Bound, Bound]],
        *,
        delta: Optional[float] = None,
        eps_max: Optional[float] = None,
        tau: Optional[float] = None,
        beta: Optional[float] = None,
        reconstruction: Optional[str] = None,
        removal: Optional[str] = None,
        rho: Optional[float] = None,
        v_min: Optional[float] = None,
        sp_min: Optional[float] = None,
        update: Optional[str] = None,
        posterior: Optional[str] = None,
        after_create: Optional[str] = None,
        pd_loss: Optional[str] = None,
        raw_densities: bool = False,
        engine: Optional[str] = None,
        parallelism: Optional[str] = None,
        refresh_every: Optional[int] = None,
        variance_floor: Optional[float] = None,
        region_delta: Optional[dict[str, Union[float, Sequence[float]]]] = None,
    ) -> None: ...
    def learn(self, z: Array) -> Optional[int]:
        """Learns one vector; returns the id of the component it created, or None."""
    def learn_many(self, z: Array) -> int:
        """Learns every row in order (one pass, GIL released); returns components created."""
    def posterior(self, z: Array) -> np.ndarray:
        """p(j | z) per component: shape (K,) for a row, (n, K) for a batch."""
    def log_likelihood(self, z: Array) -> Union[float, np.ndarray]:
        """log p(z): a float for a row, shape (n,) for a batch."""
    def most_likely(self, z: Array) -> Tuple[int, float]:
        """(id, posterior) of the most likely component of a row."""
    def recall(
        self, given: Union[str, Sequence[str]], values: Array, target: Union[str, Sequence[str]]
    ) -> Tuple[np.ndarray, np.ndarray]:
        """(mean, cov) of the target regions: (t,), (t, t) for a row; (n, t), (n, t, t) for a batch."""
    def __len__(self) -> int: ...
    @property
    def dim(self) -> int: ...
    @property
    def regions(self) -> list[Tuple[str, int, list[float], list[float]]]: ...
    @property
    def ids(self) -> np.ndarray: ...
    @property
    def means(self) -> np.ndarray: ...
    @property
    def covariances(self) -> np.ndarray: ...
    @property
    def sp(self) -> np.ndarray: ...
    @property
    def age(self) -> np.ndarray: ...
    @property
    def prior(self) -> np.ndarray: ...
    @property
    def stats(self) -> Tuple[int, int, int]:
        """(vectors learned, components created, components removed)."""
    def save(
        self,
        path: Union[str, PathLike[str]],
        *,
        overwrite: bool = False,
        wait: Optional[float] = None,
    ) -> None: ...
    @staticmethod
    def load(path: Union[str, PathLike[str]]) -> "Igmn": ...
    def to_bytes(self) -> bytes: ...
    @staticmethod
    def from_bytes(data: bytes) -> "Igmn": ...


class Agent:
    """The IGMN reinforcement-learning agent (igmn-rl's IgmnAgent); see igmn.rl."""

    bounds_from_warmup: list[int]
    def __init__(
        self,
        state: Sequence[Tuple[float, float]],
        action: Sequence[Tuple[float, float]],
        q: Tuple[float, float],
        gamma: float,
        *,
        actions: str = ...,
        levels: Optional[Union[int, Sequence[Sequence[float]], Sequence[float]]] = ...,
        refine: int = ...,
        epsilon: Optional[float] = ...,
        temperature: Optional[float] = ...,
        target: Optional[str] = ...,
        q_max: Optional[str] = ...,
        min_exploration: float = ...,
        seed: int = ...,
        exploration_halflife: Optional[float] = ...,
        n_step: int = ...,
        q_delta: Optional[float] = ...,
        state_deltas: Optional[Sequence[float]] = ...,
        support: float = ...,
        preset: Optional[str] = ...,
        delta: Optional[float] = ...,
        eps_max: Optional[float] = ...,
        tau: Optional[float] = ...,
        beta: Optional[float] = ...,
        removal: Optional[str] = ...,
        rho: Optional[float] = ...,
        variance_floor: Optional[float] = ...,
        recency: Optional[float] = ...,
        error_regions: Optional[Sequence[str]] = ...,
    ) -> None: ...
    def start(self, obs: Array) -> np.ndarray:
        """Starts an episode; the first action."""
    def act(self, obs: Array) -> np.ndarray:
        """An action with exploration (no learning)."""
    def greedy(self, obs: Array) -> np.ndarray:
        """The greedy action."""
    def q(self, obs: Array, action: Array) -> float:
        """Q̂(obs, action)."""
    def observe(
        self, obs: Array, action: Array, reward: float, next_obs: Array, terminated: bool,
        truncated: bool,
    ) -> Optional[np.ndarray]:
        """Learns the step; the next action, or None when the episode is over."""
    @property
    def units_added(self) -> int: ...
    @property
    def episodes(self) -> int: ...
    @property
    def dims(self) -> Tuple[int, int]: ...
    @property
    def state_bounds(self) -> list[Tuple[float, float]]: ...
    @property
    def action_bounds(self) -> list[Tuple[float, float]]: ...
    @property
    def network(self) -> Igmn: ...
    def to_bytes(self) -> bytes: ...
    @staticmethod
    def from_bytes(data: bytes) -> "Agent": ...
    def save(self, path: Union[str, PathLike[str]]) -> None: ...
    @staticmethod
    def load(path: Union[str, PathLike[str]]) -> "Agent": ...
