"""retarget_lib: facial motion-capture retargeting, the library under the book.

Modules (one idea each): ``markers`` (names, regions, blendshapes), ``iemocap``
(files), ``synth`` (the synthetic actor), ``clean`` (thesis section 4.1),
``data`` (which session the book reads and its rig), ``rig`` and ``solve``
(thesis section 5.1), ``protocol`` (appendix A), ``rbf`` (section 5.2),
``evaluate`` (the cost and other measures), ``characters`` (three faces),
``plotting`` and ``widgets``
(figures and frame players), ``render`` (offscreen OpenGL), ``diagrams``.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("retarget_lib")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0+unknown"
