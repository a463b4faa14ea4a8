"""The ``orbsfm`` command line: the only thing the Snakemake rules call."""
