"""Digest sidecars: written with the output, trusted only while size and mtime hold, and
an audit that a sidecar edited to match tampered bytes cannot pass."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import pytest

from orbsfm.io.atomic import atomic_directory, write_text
from orbsfm.provenance.sidecars import DigestBook, Recording, read_sidecar, sidecar_path, stat_key, trusted_sidecar
from orbsfm.provenance.trace import ProvenanceGraph, audit


def _sha(data: bytes) -> str:
    return "sha256:" + hashlib.sha256(data).hexdigest()


def test_a_written_file_gets_its_sha256_size_mtime_and_its_inputs_digests(tmp_path):
    raw = tmp_path / "raw.txt"
    raw.write_text("raw bytes")
    out = tmp_path / "out.txt"
    write_text(out, "made from raw", Recording("orbsfm test", [raw]))
    d = read_sidecar(out)
    assert d.sha256 == _sha(b"made from raw")
    assert (d.size, d.mtime_ns) == (out.stat().st_size, out.stat().st_mtime_ns)
    assert d.producer["command"] == "orbsfm test"
    assert d.inputs == {str(raw): {"sha256": _sha(b"raw bytes"), "size": 9, "mtime_ns": raw.stat().st_mtime_ns}}
    assert trusted_sidecar(out) == d


def test_a_folder_digest_is_its_content_hash_and_its_stat_covers_every_file(tmp_path):
    from orbsfm.provenance.hashing import content_hash

    out = tmp_path / "store.zarr"
    with atomic_directory(out, Recording("orbsfm test")) as tmp:
        (tmp / "c" / "0").mkdir(parents=True)
        (tmp / "c" / "0" / "0").write_bytes(b"\x01" * 100)
        (tmp / "zarr.json").write_text("{}")
    d = read_sidecar(out)
    assert d.sha256 == content_hash(out) and d.size == 102
    assert trusted_sidecar(out) is not None
    st = (out / "c" / "0" / "0").stat()
    os.utime(out / "c" / "0" / "0", ns=(st.st_atime_ns, st.st_mtime_ns + 1))  # a touched chunk deep inside
    assert stat_key(out) != (d.size, d.mtime_ns) and trusted_sidecar(out) is None


def test_a_changed_output_is_never_trusted_and_a_rewrite_replaces_the_sidecar(tmp_path):
    out = tmp_path / "out.txt"
    write_text(out, "first", Recording("orbsfm test"))
    out.write_text("other")  # same size, new mtime
    assert trusted_sidecar(out) is None
    book = DigestBook()
    assert book.digest(out) == _sha(b"other") and book.hashed == [str(out)]
    write_text(out, "second")  # a write without a recording removes the stale sidecar
    assert not sidecar_path(out).exists()


def test_a_touched_output_is_hashed_once_and_its_sidecar_re_stamped_if_the_bytes_match(tmp_path):
    out, other = tmp_path / "out.txt", tmp_path / "other.txt"
    write_text(out, "bytes", Recording("orbsfm test"))
    write_text(other, "bytes", Recording("orbsfm test"))
    st = out.stat()
    os.utime(out, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))  # what Snakemake does after each job
    other.write_text("BYTES")  # a real change
    book = DigestBook()
    assert book.digest(out) == _sha(b"bytes") and book.confirmed == [str(out)]
    assert book.digest(other) == _sha(b"BYTES") and book.confirmed == [str(out)]
    again = DigestBook()
    assert again.digest(out) == _sha(b"bytes") and again.hashed == []  # trusted from now on
    assert again.digest(other) == _sha(b"BYTES") and again.hashed == [str(other)]  # never re-stamped
    assert read_sidecar(other).sha256 == _sha(b"bytes")


def test_snakemakes_flag_inside_a_folder_changes_neither_its_hash_nor_its_stat(tmp_path):
    out = tmp_path / "store.zarr"
    with atomic_directory(out, Recording("orbsfm test")) as tmp:
        tmp.mkdir()
        (tmp / "zarr.json").write_text("{}")
    (out / ".snakemake_timestamp").write_text("")
    assert trusted_sidecar(out) is not None


def test_a_killed_writer_leaves_no_sidecar_beside_the_old_output(tmp_path):
    out = tmp_path / "out.txt"
    write_text(out, "old", Recording("orbsfm test"))
    before = sidecar_path(out).read_text()
    with pytest.raises(RuntimeError):
        with atomic_directory(out, Recording("orbsfm test")) as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed")
    assert out.read_text() == "old" and sidecar_path(out).read_text() == before


def _chain(tmp_path: Path):
    """raw -> store -> checkpoint -> prediction -> metrics, each written with its sidecar."""
    os.chdir(tmp_path)
    Path("raw").mkdir()
    Path("raw/0.png").write_bytes(b"\x00" * 5000)
    with atomic_directory("store.zarr", Recording("orbsfm prepare", ["raw"])) as tmp:
        tmp.mkdir()
        (tmp / "rgb").write_bytes(b"\x02" * 20000)
    write_text("ckpt.pt", "weights", Recording("orbsfm train", ["store.zarr"]))
    write_text("pred.txt", "poses", Recording("orbsfm infer", ["ckpt.pt", "store.zarr"]))
    write_text("gt.txt", "truth")
    write_text("m.json", "{}", Recording("orbsfm evaluate", ["pred.txt", "gt.txt"]))
    write_text("table.csv", "a\n")


def _graph(rehash: bool = False) -> ProvenanceGraph:
    g = ProvenanceGraph(rehash=rehash)
    g._learn("m.json")
    g._learn("store.zarr")
    raw = g.raw("raw")
    store = g._add("store.zarr", "prepared_store", [raw])
    g._learn("pred.txt")
    ckpt = g._add("ckpt.pt", "checkpoint", [store])
    pred = g._add("pred.txt", "prediction", [ckpt, store])
    root = g.metrics("m.json", pred, g.ground_truth("gt.txt"))
    g.add_row({"method": "x"}, root)
    return g


def test_a_table_build_reads_sidecars_not_bytes_and_rehash_gives_the_same_digests(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _chain(tmp_path)
    g = _graph()
    kinds = {k: a.digest_from for k, a in g.artifacts.items()}  # nothing touched: every digest from a record
    assert kinds == {"raw": "input entry", "store.zarr": "sidecar", "ckpt.pt": "sidecar", "pred.txt": "sidecar",
                     "gt.txt": "input entry", "m.json": "sidecar"}
    assert g.book.hashed == [] and g.book.hashed_bytes == 0
    full = _graph(rehash=True)
    assert {k: a.sha256 for k, a in full.artifacts.items()} == {k: a.sha256 for k, a in g.artifacts.items()}
    assert full.book.hashed_bytes == 5000 + 20000 + len("weights") + len("poses") + len("truth") + 2
    assert g.artifacts["pred.txt"].made_from == {"ckpt.pt": _sha(b"weights"), "store.zarr": g.artifacts["store.zarr"].sha256}
    assert audit(g.to_dict({"csv": "table.csv"})).ok


def test_an_edited_sidecar_over_tampered_bytes_breaks_the_chain_at_that_artifact(tmp_path, monkeypatch, capsys):
    from orbsfm.cli.main import main

    monkeypatch.chdir(tmp_path)
    _chain(tmp_path)
    Path("ckpt.pt").write_text("WEIGHTS")  # tampered, then its sidecar forged to match
    side = json.loads(sidecar_path("ckpt.pt").read_text())
    st = Path("ckpt.pt").stat()
    side.update(sha256=_sha(b"WEIGHTS"), size=st.st_size, mtime_ns=st.st_mtime_ns)
    sidecar_path("ckpt.pt").write_text(json.dumps(side))
    g = _graph()  # the table is rebuilt over the forgery: it trusts the forged sidecar
    assert g.artifacts["ckpt.pt"].sha256 == _sha(b"WEIGHTS") and g.artifacts["ckpt.pt"].digest_from == "sidecar"
    data = g.to_dict({"csv": "table.csv"})
    res = audit(data)
    bad = res.first_mismatch
    assert (bad.path, bad.status) == ("ckpt.pt", "unchained") and "pred.txt was made from other bytes" in bad.why
    Path("table.provenance.json").write_text(json.dumps(data))
    assert main(["audit", "table.csv"]) == 1
    assert "checkpoint ckpt.pt is unchained (pred.txt was made from other bytes" in capsys.readouterr().err
    Path("ckpt.pt").write_text("weights")  # the real bytes back: the forged provenance now fails as changed
    assert audit(data).first_mismatch.status == "changed"
