# A conda/mamba environment equivalent to the pip set-up of scripts/setup.sh,
# for readers who prefer conda. OSMesa comes from conda-forge's mesalib, and
# libGL and libGLU (which pyrender's import needs through pyglet) from libgl, libglu.
#
#   mamba env create -f environment.yml
#   conda activate retarget
#   pip install --no-deps pyrender==0.1.45     # see below
#   pip install --no-deps -e .
#
# pyrender is installed with --no-deps after the environment exists: its only
# release pins PyOpenGL==3.1.0, whose OSMesa binding cannot create a context;
# the PyOpenGL 3.1.10 below works with both OSMesa and EGL. (A pip section
# cannot say --no-deps for one package, so it is not listed there.)
# For a CPU-only torch, add PyTorch's CPU wheel index to pip's configuration
# first; otherwise pip may fetch a large CUDA build.
# The pip section installs requirements.lock, the exact versions that
# scripts/setup.sh installs (scripts/lock.py makes it from pyproject.toml's
# ranges); tests/test_environment.py checks that the two agree.
name: retarget
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - mesalib        # libOSMesa: software OpenGL without a display
  - libgl          # pyrender imports pyglet, which loads libGL ...
  - libglu         # ... and libGLU at import time
  - c-compiler     # builds the LSTM kernel (src/retarget_lib/rnn/lstm_cell.c) at first use
  - pip:
      - -r requirements.lock
