# Software for every rule when run with --use-conda (e.g. on a cluster without the
# package installed); the project itself is installed from this checkout.
channels:
  - conda-forge
dependencies:
  - python>=3.11
  - pip
  - pip:
      - -e ../..
