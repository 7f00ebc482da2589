"""Type stubs of the native half of isdlab (built from python/src)."""

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

class IsdlabError(ValueError):
    """Bad input: the message names the parameter, key or value at fault."""

class IsdlabRuntimeError(RuntimeError):
    """A failure that is not the input's (no GPU adapter, a failed backend)."""

class Config:
    """A run's configuration (the command line's ``--config``)."""

    def __init__(
        self,
        source: Optional[str] = None,
        *,
        toml: Optional[str] = None,
        overrides: Optional[dict] = None,
    ) -> None: ...
    def to_toml(self) -> str: ...

class Design:
    """A design: a network, its values, its conditions and its row."""

    id: str
    expression: str
    topology: str
    preset: Optional[str]
    values: Dict[str, float]
    drawn: List[str]
    backend: str
    objectives: List[str]
    metrics: Dict[str, float]
    passive: Dict[str, float]
    cv: Optional[float]
    origin: Dict[str, Any]
    knee: bool
    reference: Optional[Dict[str, Any]]
    isdlab_version: str
    config: Config
    conditions: Config
    source: str
    def to_toml(self) -> str: ...
    def save(self, path: Union[str, os.PathLike]) -> None: ...
    def to_dict(self) -> Dict[str, Any]: ...

def load_design(
    path: Union[str, os.PathLike], id: Optional[str] = None, knee: bool = False
) -> Design: ...
def front_designs(path: Union[str, os.PathLike]) -> Tuple[List[Design], Optional[int]]: ...

class SuspensionModel:
    """``isdlab optimize --topology``'s problem on a backend of its own."""

    def __init__(
        self,
        topology: str,
        config: Optional[Config] = None,
        backend: str = "cpu",
        roads: int = 1,
        threads: Optional[int] = None,
        objectives: Optional[List[str]] = None,
        constraints: Optional[List[str]] = None,
    ) -> None: ...
    def variables(self) -> List[str]: ...
    def bounds(self) -> Tuple[List[float], List[float]]: ...
    def objectives(self) -> List[str]: ...
    def constraints(self) -> List[str]: ...
    def constraint_specs(self) -> List[str]: ...
    def evaluate(
        self, x: npt.NDArray[np.float64]
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

def evaluate_batch(
    topology: str,
    names: Sequence[str],
    values: npt.NDArray[np.float64],
    config: Optional[Config] = None,
    maneuver: Optional[str] = None,
    road_seeds: Optional[Sequence[int]] = None,
    backend: str = "cpu",
    threads: Optional[int] = None,
) -> Tuple[List[str], npt.NDArray[np.float64], npt.NDArray[np.bool_]]: ...
def simulate_one(
    topology: Optional[str] = None,
    params: Sequence[Tuple[str, float]] = ...,
    config: Optional[Config] = None,
    maneuver: Optional[str] = None,
    road_seed: Optional[int] = None,
    trace: bool = False,
    backend: Optional[str] = None,
    design: Optional[Design] = None,
) -> Dict[str, Any]: ...
def metric_schema() -> List[Tuple[str, str, str, str, bool]]: ...
def networks_json(elements: str, support: bool = True, max: int = 100000) -> str: ...
def topology_json(name: str, params: Sequence[Tuple[str, float]] = ...) -> str: ...
