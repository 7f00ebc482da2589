from typing import Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from ._isdlab import Config as Config
from ._isdlab import IsdlabError as IsdlabError
from ._isdlab import IsdlabRuntimeError as IsdlabRuntimeError
from ._isdlab import __version__ as __version__

METRIC_SCHEMA: List[Tuple[str, str, str, str, bool]]
METRICS: List[str]
METRIC_UNITS: Dict[str, str]

Params = Union[Mapping[str, Sequence[float]], npt.NDArray[np.float64]]

def evaluate(
    topology: str,
    params: Params,
    *,
    param_names: Optional[Sequence[str]] = None,
    config: Optional[Config] = None,
    maneuver: Optional[str] = None,
    road_seeds: Optional[Sequence[int]] = None,
    backend: str = "cpu",
    threads: Optional[int] = None,
) -> Dict[str, npt.NDArray]: ...
def simulate(
    topology: str = "passive",
    params: Optional[Mapping[str, float]] = None,
    *,
    config: Optional[Config] = None,
    maneuver: Optional[str] = None,
    road_seed: Optional[int] = None,
    trace: bool = False,
    backend: str = "cpu",
) -> Dict[str, object]: ...
def networks(elements: str, *, support: bool = True, max: int = 100000) -> List[dict]: ...

class Network:
    name: str
    expression: str
    numerator: npt.NDArray[np.float64]
    denominator: npt.NDArray[np.float64]
    values: Dict[str, float]
    def __init__(self, expression: str, **values: float) -> None: ...
    def admittance(self, omega: npt.ArrayLike) -> npt.NDArray[np.complex128]: ...
