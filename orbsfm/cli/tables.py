"""``orbsfm table`` (a table's CSV, Markdown and provenance) and ``orbsfm audit``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


from orbsfm.cli.arguments import json_option
from orbsfm.errors import InputError, InvalidValueError
from orbsfm.io.atomic import write_texts
from orbsfm.io.readers import read_json, read_yaml
from orbsfm.tables.build import build_table, to_markdown
from orbsfm.provenance.trace import audit, provenance_path, trace
from orbsfm.tables.spec import TABLE_CONFIG_KEYS, table_specs


def _table_config(values) -> dict:
    keys = TABLE_CONFIG_KEYS
    if not isinstance(values, dict) or set(values) != set(keys):
        raise InvalidValueError(f"--config must be orbsfm.tables.spec.table_config()'s mapping, keys {list(keys)}")
    return values


def run(args: argparse.Namespace) -> int:
    return _audit(args) if args.command == "audit" else _table(args)


def _table(args: argparse.Namespace) -> int:
    specs = table_specs(_table_config(json_option(args.config, "--config")))
    if args.table not in specs:
        raise InvalidValueError(f"--table: {args.table!r} has no cells under this --config "
                                f"(tables with cells: {sorted(specs) or 'none'})")
    spec = specs[args.table]
    graph = trace(spec, rehash=args.rehash)  # one walk of the chain: the provenance file, the rows' seed and code
    table = build_table(spec, graph)
    paper = read_yaml(spec.paper, "paper table file", expect=dict) if spec.paper else None
    md = to_markdown(table, paper, spec.synthetic)
    out = Path(args.out)
    md_path = out.with_suffix(".md")
    write_texts({out: table.to_csv(), md_path: md + "\n"})
    write_texts({provenance_path(out): json.dumps(graph.to_dict({"csv": str(out), "md": str(md_path)}), indent=1) + "\n"})
    print(md)
    d = graph.digest_summary()
    print(f"provenance: {d['artifacts']} artifacts; digests from {d.get('sidecar', 0)} sidecars, "
          f"{d.get('input entry', 0)} producers' input records; {d.get('confirmed', 0)} touched since their "
          f"sidecar and {d.get('hashed', 0)} without one hashed ({d['hashed_bytes'] / 1e6:.1f} MB read)",
          file=sys.stderr)
    return 0


def _audit(args: argparse.Namespace) -> int:
    prov = provenance_path(args.table)
    if not prov.is_file():
        raise InputError(prov, f"no provenance file for {args.table} (build the table with the workflow first)")
    data = read_json(prov, "provenance file", expect=dict)
    res = audit(data)
    if not args.quiet_tree:
        print("\n".join(res.lines))
    code = data.get("code", {})
    print(f"built by orbsfm {code.get('orbsfm')} at {code.get('git_commit')}{' (dirty)' if code.get('dirty') else ''}; "
          f"{len(res.checks)} links, {len({c.path for c in res.checks})} artifacts re-hashed")
    for path, status in res.tables.items():
        if status != "ok":
            print(f"audit FAILED: {path} is {status} since the provenance was written", file=sys.stderr)
            return 1
    bad = res.first_mismatch
    if bad is not None:
        why = {"changed": "its content no longer matches the hash recorded when the table was built",
               "missing": "it was there when the table was built",
               "unchained": bad.why}[bad.status]
        print(f"audit FAILED: {bad.kind} {bad.path} is {bad.status} ({why})", file=sys.stderr)
        return 1
    print("audit passed: every artifact matches its recorded hash and the digests recorded by what was made from it")
    return 0
