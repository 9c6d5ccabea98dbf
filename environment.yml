# Conda environment: `conda env create -f environment.yml && conda activate fourdface &&
# pip install --no-deps -e .`; `snakemake --use-conda` builds it for every rule too. The
# same dependencies as pyproject.toml (the canonical install; tests/test_packaging.py keeps
# the two in step); packages conda-forge does not carry come from PyPI (pip section).
name: fourdface
channels:
  - conda-forge
  - bioconda
  - nodefaults
dependencies:
  - python>=3.11
  - pip
  - numpy>=1.26
  - numba>=0.60
  - scipy>=1.11
  - pandas>=2.1
  - pyyaml>=6.0
  - jsonschema>=4.18
  - matplotlib>=3.8
  - moderngl>=5.8
  - snakemake>=8.20
  - trimesh>=4.0
  - scikit-learn>=1.3
  - imageio-ffmpeg>=0.5
  # test extras
  - pytest>=8.0
  - hypothesis>=6.90
  - ruff>=0.6
  - pytest-benchmark>=4.0
  - selenium>=4.20
  # test and cluster extras (bioconda)
  - snakemake-executor-plugin-slurm>=2.8
  - pip:
      - opencv-contrib-python-headless>=4.8
      - pympi-ling>=1.70
      - libigl>=2.5
