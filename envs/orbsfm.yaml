# Conda environment for every orbsfm rule (`snakemake --sdm conda`).
# Same pins as pyproject.toml (tests/test_project.py checks they agree).
# The last pip line installs this repository itself, so rules find `orbsfm`.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - gperftools                    # tcmalloc, which `orbsfm` starts itself under (orbsfm/cli/allocator.py)
  - pip
  - pip:
      - torch==2.14.1
      - torchvision==0.29.1
      - snakemake==9.27.1
      - opencv-python-headless==4.12.0.88
      - numpy==2.2.6
      - zarr==3.1.6
      - numcodecs==0.16.6
      - h5py==3.16.0
      - pykitti==0.3.1
      - tqdm==4.70.1
      - matplotlib==3.11.2
      - pytest==9.2.0
      - jsonschema==4.26.0
      - PyYAML==6.0.4
      - snakemake-executor-plugin-cluster-generic==1.0.9
      - pytest-xdist==3.9.0
      - -e ..
