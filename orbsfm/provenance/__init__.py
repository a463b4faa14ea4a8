"""Where every file came from, in one package.

* :mod:`~orbsfm.provenance.hashing`: content hashes of files and folders;
* :mod:`~orbsfm.provenance.sidecars`: the digest sidecar beside each output, its trust
  rule (size + mtime) and the producer record, written through
  :func:`orbsfm.io.atomic.atomic_path`'s rename hook;
* :mod:`~orbsfm.provenance.versions`: the code-version facts (git commit, package and
  library versions) that stores and sidecars record;
* :mod:`~orbsfm.provenance.trace`: the chain of a table row back to raw files, its graph
  and ``orbsfm audit``;
* :mod:`~orbsfm.provenance.sources`: the package files a rule runs (its code inputs).

It sits above :mod:`orbsfm.io` (it writes sidecars with io's atomic writes) and below
every stage and the tables, which read it; it knows nothing of them.
"""
