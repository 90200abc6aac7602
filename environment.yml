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
# tests/test_environment.py checks that the pip section names exactly the
# packages and versions of pyproject.toml.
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
      # [project.dependencies]
      - numpy>=2.0,<3
      - scipy>=1.11
      - torch==2.13.0
      - matplotlib>=3.8
      - ipywidgets>=8.1
      - ipython>=8.20
      - trimesh>=4.0
      - PyOpenGL==3.1.10
      - freetype-py>=2.4
      - imageio>=2.31
      - imageio-ffmpeg>=0.5
      - networkx>=3.0
      - Pillow>=10.0
      - pyglet>=1.5,<2
      - six>=1.16
      - tqdm>=4.66
      - ezc3d>=1.5
      # [project.optional-dependencies] book
      - jupyter-book>=1.0.4,<2
      - sphinx-exercise>=1.0
      - ipykernel>=6.29
      - nbclient>=0.10
      - nbformat>=5.10
      - jupyterlab>=4.2,<5
      # [project.optional-dependencies] test
      - pytest>=8.0
      - nbval>=0.11
      - hypothesis>=6.100
      - ruff>=0.6
      - mypy>=1.10
      - playwright>=1.45
      - c3d>=0.5
      - pygltflib>=1.16
      - coverage>=7.4
