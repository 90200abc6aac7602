"""The radial basis function network of thesis section 5.2 (after Broomhead and Lowe).

An RBFN maps one frame of motion capture ``x`` (the 159 coordinates of the
53 face markers) to each blendshape weight as a weighted sum of kernels
centred on its training frames ``x_1 .. x_N``::

    f_b(x) = sum_j W[j, b] * phi_j(x)

The thesis's kernel is Hardy's multiquadric, ``phi_j(x) = sqrt(|x - x_j|^2 + s_j^2)``,
with ``s_j`` the distance from centre ``j`` to its nearest other centre, so
each centre's kernel is as wide as the gap around it. Training solves the
interpolation conditions ``H W = T`` with ``H[i, j] = phi_j(x_i)`` and ``T``
the solved weights of the training frames: one linear solve (an LU
factorisation, never an explicit inverse) gives all 14 columns of ``W`` at once.

Choices the thesis leaves open, made here:

* **Clipping.** Interpolated weights can leave [0, 1] between centres;
  ``predict`` clips them to [0, 1] by default (``clip=False`` shows the raw
  values), because characters and the thesis's Unity step accept only that
  range and the cost is computed on what a character would show.
* **Duplicate frames.** Two identical training frames make ``H`` singular (two
  equal rows) and their ``s_j`` zero. ``fit`` finds them and raises, naming
  the rows; ``on_duplicate="merge"`` keeps one of each and averages their
  targets, with a warning that says how many were merged.
* **Other kernels** for exercises: Gaussian ``exp(-r^2 / s_j^2)``, inverse
  multiquadric ``1 / sqrt(r^2 + s_j^2)``, thin-plate spline ``r^2 log r``
  (which ignores ``s_j``). ``scale`` multiplies every ``s_j``; ``ridge`` adds
  ``ridge * I`` to ``H``, trading exact interpolation for stability.

Distances are computed as ``|x|^2 + |c|^2 - 2 x.c`` on coordinates centred on
the centres' mean (one matrix product, fast and, after centring, accurate to
about 1e-12 relative), clipped at zero.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np

from .markers import BLENDSHAPES, FACE_MARKERS

KERNELS: tuple[str, ...] = ("hardy", "gaussian", "inverse_multiquadric", "thin_plate")
"""Kernels :class:`RBFN` knows; ``"hardy"`` is the thesis's."""

_CHUNK = 1024  # query rows per block in predict: temporaries stay small and in cache


# Each kernel maps squared distances r2 (overwritten: it is a temporary) and
# squared widths s2 to kernel values.


def _hardy(r2: np.ndarray, s2: np.ndarray) -> np.ndarray:
    r2 += s2
    return np.sqrt(r2, out=r2)


def _gaussian(r2: np.ndarray, s2: np.ndarray) -> np.ndarray:
    r2 /= -s2
    return np.exp(r2, out=r2)


def _inverse_multiquadric(r2: np.ndarray, s2: np.ndarray) -> np.ndarray:
    r2 += s2
    np.sqrt(r2, out=r2)
    return np.divide(1.0, r2, out=r2)


def _thin_plate(r2: np.ndarray, s2: np.ndarray) -> np.ndarray:
    del s2  # scale-free
    zero = r2 == 0
    r2[zero] = 1.0  # log 1 = 0 gives the limit r^2 log r -> 0
    return np.multiply(0.5 * r2, np.log(r2), out=r2)


_KERNEL_FUNCTIONS: dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    "hardy": _hardy,
    "gaussian": _gaussian,
    "inverse_multiquadric": _inverse_multiquadric,
    "thin_plate": _thin_plate,
}


def as_features(frames: np.ndarray, name: str = "frames") -> np.ndarray:
    """Frames ``(N, 53, 3)`` flattened to ``(N, 159)``; ``(N, D)`` input is taken as it is.

    Raises ``ValueError`` for any other shape and for missing or infinite values
    (the RBFN needs cleaned frames).
    """
    x = np.asarray(frames, dtype=np.float64)
    if x.ndim == 3 and x.shape[1:] == (len(FACE_MARKERS), 3):
        x = x.reshape(len(x), 3 * len(FACE_MARKERS))
    elif x.ndim != 2:
        raise ValueError(
            f"{name} must be (N, {len(FACE_MARKERS)}, 3) face markers or (N, D) features, "
            f"got shape {x.shape}"
        )
    if np.isfinite(x.sum()):  # one cheap pass; NaN or inf anywhere makes the sum non-finite
        return x
    bad = np.flatnonzero(~np.isfinite(x).all(axis=1))
    if len(bad):
        raise ValueError(
            f"{name} has missing or infinite values in {len(bad)} rows (first: row {bad[0]}); "
            "clean the frames first"
        )
    return x


def duplicate_groups(x: np.ndarray) -> list[np.ndarray]:
    """Row indices of ``x`` that hold identical frames, one array per repeated frame."""
    _, inverse, counts = np.unique(x, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    return [np.flatnonzero(inverse == g) for g in np.flatnonzero(counts > 1)]


class RBFN:
    """A radial basis function network from frames to blendshape weights.

    Args:
        kernel: one of ``KERNELS``; ``"hardy"`` (the default) is the thesis's.
        scale: factor on every centre's width ``s_j`` (1 in the thesis).
        ridge: added to the diagonal of ``H`` (0 in the thesis: exact interpolation).
        clip: clip predictions to [0, 1] (see the module docstring).
        on_duplicate: ``"raise"`` (default) or ``"merge"`` for identical training frames.

    After :meth:`fit`: ``centres`` ``(N, D)``, ``widths`` ``(N,)`` (the ``s_j``
    after ``scale``) and ``coef`` ``(N, K)`` (the linear weights ``W``).
    """

    def __init__(
        self,
        kernel: str = "hardy",
        *,
        scale: float = 1.0,
        ridge: float = 0.0,
        clip: bool = True,
        on_duplicate: str = "raise",
    ) -> None:
        if kernel not in KERNELS:
            raise ValueError(f"RBFN: kernel must be one of {KERNELS}, got {kernel!r}")
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"RBFN: scale must be a positive number, got {scale!r}")
        if not (np.isfinite(ridge) and ridge >= 0):
            raise ValueError(f"RBFN: ridge must be a number >= 0, got {ridge!r}")
        if on_duplicate not in ("raise", "merge"):
            raise ValueError(f"RBFN: on_duplicate must be 'raise' or 'merge', got {on_duplicate!r}")
        self.kernel, self.scale, self.ridge = kernel, float(scale), float(ridge)
        self.clip, self.on_duplicate = clip, on_duplicate
        self._phi = _KERNEL_FUNCTIONS[kernel]

    def __repr__(self) -> str:
        return (
            f"RBFN(kernel={self.kernel!r}, scale={self.scale}, ridge={self.ridge}, "
            f"clip={self.clip}, on_duplicate={self.on_duplicate!r})"
        )

    def fit(self, frames: np.ndarray, weights: np.ndarray) -> RBFN:
        """Place a centre on every training frame and solve ``H W = weights``.

        Args:
            frames: ``(N, 53, 3)`` cleaned face markers, or ``(N, D)`` features.
            weights: ``(N, K)`` targets, normally the solved blendshape weights (K = 14).
        """
        x = as_features(frames)
        t = np.asarray(weights, dtype=np.float64)
        if t.ndim == 1:
            t = t[:, None]
        if t.ndim != 2 or len(t) != len(x):
            raise ValueError(
                f"RBFN.fit: weights must be ({len(x)}, {len(BLENDSHAPES)}) for {len(x)} frames, "
                f"got {t.shape}"
            )
        if not np.isfinite(t).all():
            raise ValueError("RBFN.fit: weights has missing or infinite values")
        groups = duplicate_groups(x)
        if groups:
            shown = "; ".join(", ".join(map(str, g)) for g in groups[:5])
            if self.on_duplicate == "raise":
                raise ValueError(
                    f"RBFN.fit: {len(groups)} training frames occur more than once (rows {shown}"
                    f"{' ...' if len(groups) > 5 else ''}); identical centres make H singular. "
                    "Remove them or pass on_duplicate='merge'"
                )
            keep = np.ones(len(x), dtype=bool)
            t = t.copy()
            for g in groups:
                t[g[0]] = t[g].mean(axis=0)
                keep[g[1:]] = False
            warnings.warn(
                f"RBFN.fit: merged {int((~keep).sum())} repeated training frames into "
                f"{len(groups)} centres (targets averaged)",
                stacklevel=2,
            )
            x, t = x[keep], t[keep]
        if len(x) < 2:
            raise ValueError(f"RBFN.fit: needs at least 2 distinct training frames, got {len(x)}")
        self.offset = x.mean(axis=0)
        self.centres = x
        c = x - self.offset
        self._minus_2ct = np.ascontiguousarray(-2.0 * c.T)
        self._cc = np.einsum("ij,ij->i", c, c)[None, :]
        d2 = self._squared_distances(c)
        np.fill_diagonal(d2, 0.0)
        nearest = d2.copy()
        np.fill_diagonal(nearest, np.inf)
        self.widths = self.scale * np.sqrt(nearest.min(axis=1))
        self._s2 = self.widths[None, :] ** 2
        h = self._phi(d2, self._s2)
        if self.ridge:
            h[np.diag_indices_from(h)] += self.ridge
        try:
            coef = np.linalg.solve(h, t)  # LU with partial pivoting (LAPACK gesv)
        except np.linalg.LinAlgError as err:
            raise ValueError(
                f"RBFN.fit: the {len(x)} x {len(x)} kernel matrix is singular for kernel "
                f"{self.kernel!r} ({err}); try ridge > 0 or another selection of frames"
            ) from err
        if not np.isfinite(coef).all():
            raise ValueError(
                f"RBFN.fit: solving the kernel system gave non-finite weights for kernel "
                f"{self.kernel!r}; try ridge > 0"
            )
        self.coef = coef
        return self

    def predict(self, frames: np.ndarray) -> np.ndarray:
        """``(M, K)`` weights for frames ``(M, 53, 3)`` (or ``(M, D)``), clipped to [0, 1] if ``clip``."""
        self._check_fitted()
        x = self._features(frames)
        out = np.empty((len(x), self.coef.shape[1]))
        for lo in range(0, len(x), _CHUNK):
            np.matmul(self._kernel(x[lo : lo + _CHUNK]), self.coef, out=out[lo : lo + _CHUNK])
        if self.clip:
            np.clip(out, 0.0, 1.0, out=out)
        return out

    def _features(self, frames: np.ndarray) -> np.ndarray:
        x = as_features(frames)
        if x.shape[1] != self.centres.shape[1]:
            raise ValueError(
                f"frames have {x.shape[1]} values per row; the network was fitted on "
                f"{self.centres.shape[1]}"
            )
        return x

    def _squared_distances(self, xc: np.ndarray) -> np.ndarray:
        """``(N, M)`` squared distances from centred frames to the centres, clipped at 0.

        ``|x|^2 + |c|^2 - 2 x.c``, the centres' terms worked out once in :meth:`fit`.
        """
        r2 = xc @ self._minus_2ct
        r2 += np.einsum("ij,ij->i", xc, xc)[:, None]
        r2 += self._cc
        return np.maximum(r2, 0.0, out=r2)

    def _kernel(self, x: np.ndarray) -> np.ndarray:
        return self._phi(self._squared_distances(x - self.offset), self._s2)

    def _check_fitted(self) -> None:
        if not hasattr(self, "coef"):
            raise RuntimeError("RBFN: call fit(frames, weights) before predicting")


# Which column of Table 6 is which: the thesis's text names the per-coordinate
# selection first and the per-marker one (distance to the origin) second, and
# its table's columns read "each value" then "each xyz"; this library takes
# them in that order.


def minmax_markers(frames: np.ndarray) -> np.ndarray:
    """Table 6's "min/max each xyz": per marker, the frames nearest to and farthest from the origin.

    Frames ``(N, 53, 3)``; returns the sorted distinct row indices (at most
    106), a frame that is an extreme of several markers counted once, as in
    the thesis.
    """
    x = np.asarray(frames, dtype=np.float64)
    if x.ndim != 3 or x.shape[1:] != (len(FACE_MARKERS), 3):
        raise ValueError(f"frames must be (N, {len(FACE_MARKERS)}, 3), got {x.shape}")
    r = np.linalg.norm(x, axis=2)
    return np.unique(np.concatenate([r.argmin(axis=0), r.argmax(axis=0)]))


def minmax_coordinates(frames: np.ndarray) -> np.ndarray:
    """Table 6's "min/max each value": per coordinate of every marker, its lowest and highest frame.

    Frames ``(N, 53, 3)`` or ``(N, D)``; returns sorted distinct row indices (at most ``2 D``).
    """
    x = as_features(frames)
    return np.unique(np.concatenate([x.argmin(axis=0), x.argmax(axis=0)]))
