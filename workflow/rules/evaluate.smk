# predictions + ground truth -> metrics/{run}/{adapt_id}/{dataset}/{sequence}.json
# (+ .segments.txt, the devkit's per-segment rows). Ground truth: the odometry
# download's own poses/NN.txt (what the paper's evaluator reads); for vKITTI2,
# the prepared store's poses written as a KITTI pose file. Prediction folders
# named under tables.table1.external are evaluated by the same command.

# the protocol, the same for every prediction (config `evaluation`, defaults filled in)
EVALUATE_PARAMS = dict(align=EVAL["align"], precision=EVAL["precision"],
                       lengths=" ".join(f"{v:g}" for v in EVAL["segment_lengths"]))
EVALUATE_SHELL = ("orbsfm evaluate --gt {input.gt} --pred {input.pred} --align {params.align} --precision {params.precision} "
                  "--lengths {params.lengths} --store {input.store} --out {output.metrics} "
                  "--segments {output.segments} > {log} 2>&1")


rule groundtruth:
    output:
        "groundtruth/{dataset}/{sequence}.txt",
    input:
        **STORE_POSES_INPUT,
    wildcard_constraints:
        dataset="vkitti2|kitti_raw",
    threads: threads_of("evaluate")
    resources:
        **resources_of("evaluate"),
    log:
        "logs/groundtruth/{dataset}/{sequence}.log",
    conda:
        ENV
    shell:
        "orbsfm export-poses --store {input.store} --out {output} > {log} 2>&1"


rule evaluate:
    output:
        metrics="metrics/{run}/{adapt_id}/{dataset}/{sequence}.json",
        segments="metrics/{run}/{adapt_id}/{dataset}/{sequence}.segments.txt",
    input:
        gt=ground_truth_file,
        pred="predictions/{run}/{adapt_id}/{dataset}/{sequence}.txt",
        store="prepared/{dataset}/{sequence}.zarr",  # its dynamic mask splits the RPE (synthetic traffic)
        src=sources("orbsfm.cli.evaluate"),
    params:
        **EVALUATE_PARAMS,
    wildcard_constraints:
        run="|".join([*RUNS, "constant_velocity"]),
    threads: threads_of("evaluate")
    resources:
        **resources_of("evaluate"),
    log:
        "logs/evaluate/{run}/{adapt_id}/{dataset}/{sequence}.log",
    conda:
        ENV
    shell:
        EVALUATE_SHELL


rule evaluate_external:
    output:
        metrics="metrics/external/{label}/{dataset}/{sequence}.json",
        segments="metrics/external/{label}/{dataset}/{sequence}.segments.txt",
    input:
        gt=ground_truth_file,
        pred=lambda w: f"{EXTERNAL[w.label]}/{w.sequence}.txt",
        store="prepared/{dataset}/{sequence}.zarr",
        src=sources("orbsfm.cli.evaluate"),
    params:
        **EVALUATE_PARAMS,
    wildcard_constraints:
        label="|".join(EXTERNAL) or "no-external-configured",
    threads: threads_of("evaluate")
    resources:
        **resources_of("evaluate"),
    log:
        "logs/evaluate/external/{label}/{dataset}/{sequence}.log",
    conda:
        ENV
    shell:
        EVALUATE_SHELL
