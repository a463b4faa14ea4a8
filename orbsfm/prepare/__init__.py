"""The preparation stage: native trees -> prepared/{dataset}/{sequence}.zarr."""
