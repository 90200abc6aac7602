"""The thesis's recurrent retargeter (section 5.3): quantised weights, LSTM classifiers, post-processing.

* :mod:`.quantise`: weights as classes, one stage (``basic``) or two
  (``ceil``, ``floor``, ``round``), section 5.3.1.
* :mod:`.batched`: many independent LSTM classifiers trained as one stack.
* :mod:`.model`: :class:`RNNConfig` and :class:`RNNRetargeter` (Algorithm 1).
* :mod:`.postprocess`: the smoothing of section 4.2.
"""

from .model import DIRECTIONS, INPUTS, RNNConfig, RNNRetargeter, fit_many, fit_shared
from .postprocess import READINGS, postprocess
from .quantise import SCHEMES, join_weights, split_weights

__all__ = [
    "DIRECTIONS",
    "INPUTS",
    "READINGS",
    "SCHEMES",
    "RNNConfig",
    "RNNRetargeter",
    "fit_many",
    "fit_shared",
    "join_weights",
    "postprocess",
    "split_weights",
]
