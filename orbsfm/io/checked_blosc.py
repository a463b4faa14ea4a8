"""zarr's blosc codec with a length check before it decodes.

c-blosc 1 (numcodecs 0.16) decodes a chunk from its 16-byte header alone: it is never told
how many bytes the buffer holds. A chunk file cut short (a full disk, a killed copy) is then
read past its end: other values, or a segmentation fault (seen with numcodecs 0.16.6 on an
ORB chunk cut to half; zarr-developers/numcodecs issue 228, open). The header's ``cbytes``
is the encoded length, so a chunk whose length differs is refused here as a ``ValueError``,
which the store readers turn into an error that names the store and the frames. A chunk of
the right length has every offset inside it checked by c-blosc itself against that same
``cbytes``.

Installed by :func:`install` (zarr's documented way to pick a codec's implementation,
``codecs.blosc`` in its config); :func:`orbsfm.io.store.open_complete_group` calls it before
it opens a store.
"""

from __future__ import annotations

import struct

from zarr.codecs import BloscCodec
from zarr.core.buffer import Buffer
from zarr.core.array_spec import ArraySpec

HEADER = 16  # version, versionlz, flags, typesize, nbytes, blocksize, cbytes


def check_length(data: bytes | memoryview) -> None:
    """Raise ``ValueError`` unless ``data`` is a whole blosc chunk by its header's ``cbytes``."""
    if len(data) < HEADER:
        raise ValueError(f"a blosc chunk of {len(data)} bytes, shorter than its {HEADER}-byte header")
    cbytes = struct.unpack_from("<I", data, 12)[0]
    if cbytes != len(data):
        raise ValueError(f"a blosc chunk of {len(data)} bytes whose header says {cbytes}")


class CheckedBloscCodec(BloscCodec):
    """:class:`zarr.codecs.BloscCodec` that refuses a chunk whose length is not its header's."""

    def _decode_sync(self, chunk_bytes: Buffer, chunk_spec: ArraySpec) -> Buffer:
        check_length(memoryview(chunk_bytes.as_numpy_array()).cast("B"))
        return super()._decode_sync(chunk_bytes, chunk_spec)


_installed = False


def install() -> None:
    """Make zarr decode every blosc chunk through :class:`CheckedBloscCodec` (idempotent)."""
    global _installed
    if _installed:
        return
    import zarr
    from zarr.registry import register_codec

    register_codec("blosc", CheckedBloscCodec)
    zarr.config.set({"codecs.blosc": f"{__name__}.{CheckedBloscCodec.__name__}"})
    _installed = True
