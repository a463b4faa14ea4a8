# metrics -> results/{table}.csv (tidy rows + protocol columns), .md (the paper's
# layout beside the paper's own values) and .provenance.json (each row's chain
# of content hashes; `orbsfm audit results/{table}.csv` re-checks it).


rule table:
    output:
        csv=report("results/{table}.csv", caption="../report/table.rst", category="Tables"),
        md="results/{table}.md",
        provenance="results/{table}.provenance.json",
    input:
        metrics=lambda w: [c["metrics"] for c in table_cells(w.table)],
        paper=TABLES.get("paper", []),
        src=sources("orbsfm.cli.tables"),
    params:
        spec=lambda w: json.dumps(table_spec(w.table), sort_keys=True),
    wildcard_constraints:
        table="table1|table2|table3",
    threads: threads_of("table")
    resources:
        **resources_of("table"),
    log:
        "logs/tables/{table}.log",
    conda:
        ENV
    shell:
        "orbsfm table --spec {params.spec:q} --out {output.csv} > {log} 2>&1"
