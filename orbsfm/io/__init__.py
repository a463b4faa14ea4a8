"""Readers of the native dataset layouts, image decoding and the zarr stores."""
