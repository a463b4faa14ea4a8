# metrics -> results/{table}.csv (tidy rows + protocol columns), .md (the paper's
# layout beside the paper's own values) and .provenance.json (each row's chain
# of content hashes; `orbsfm audit results/{table}.csv` re-checks it).


rule table:
    output:
        csv=report("results/{table}.csv", caption="../report/table.rst", category="Tables"),
        md="results/{table}.md",
        provenance="results/{table}.provenance.json",
    input:
        # every file a number depends on: metrics, predictions, records, adapted weights,
        # checkpoints and their training config, ground truth, stores, the paper's values
        cells=lambda w: TABLE_SPECS[w.table].inputs(),
        src=sources("orbsfm.cli.tables"),
    params:
        config=json.dumps(TABLE_CONFIG, sort_keys=True),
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
        "orbsfm table --config {params.config:q} --table {wildcards.table} --out {output.csv} > {log} 2>&1"
