# models/{run} + test stores -> predictions/{run}/{adapt_id}/{dataset}/{sequence}.txt
# (KITTI pose file) + .h5 (per-frame outputs; under SOA also every snippet's
# losses and the selected pass) + .pt (adapted weights; the trained checkpoint
# is only read). adapt_id "none" = plain inference. The constant-velocity guess
# (a straight line, the reference every method must beat) is predictions/constant_velocity/none/.

# what plain inference and SOA read and pass alike
PREDICT_INPUT = dict(checkpoint="models/{run}/checkpoint_best.pt", store="prepared/{dataset}/{sequence}.zarr",
                     orb=test_orb_input, src=sources("orbsfm.cli.infer"))
PREDICT_ARGS = ("--checkpoint {input.checkpoint} --store {input.store} {params.orb} "
                "--out {output.poses} --record {output.record} --threads {threads}")
TEST_DATASETS = "kitti_odometry|vkitti2|kitti_raw"
PREDICT_WILDCARDS = dict(run="|".join(RUNS) or "no-run-configured", dataset=TEST_DATASETS)


rule infer:
    output:
        poses="predictions/{run}/none/{dataset}/{sequence}.txt",
        record="predictions/{run}/none/{dataset}/{sequence}.h5",
    input:
        **PREDICT_INPUT,
    params:
        orb=test_orb_arg,
    wildcard_constraints:
        **PREDICT_WILDCARDS,
    threads: threads_of("infer")
    resources:
        **resources_of("infer"),
    log:
        "logs/infer/{run}/none/{dataset}/{sequence}.log",
    conda:
        ENV
    shell:
        f"orbsfm -q infer {PREDICT_ARGS} > {{log}} 2>&1"


rule adapt:
    output:
        poses="predictions/{run}/{adapt_id}/{dataset}/{sequence}.txt",
        record="predictions/{run}/{adapt_id}/{dataset}/{sequence}.h5",
        weights="predictions/{run}/{adapt_id}/{dataset}/{sequence}.pt",
    input:
        **PREDICT_INPUT,
    params:
        orb=test_orb_arg,
        options=lambda w: json.dumps(ADAPT[w.adapt_id], sort_keys=True),
    wildcard_constraints:
        adapt_id="|".join(ADAPT) or "no-soa-configured",
        **PREDICT_WILDCARDS,
    threads: threads_of("adapt")
    resources:
        **resources_of("adapt"),
    log:
        "logs/adapt/{run}/{adapt_id}/{dataset}/{sequence}.log",
    conda:
        ENV
    shell:
        f"orbsfm -q adapt {PREDICT_ARGS} --options {{params.options:q}} "
        "--adapted-checkpoint {output.weights} > {log} 2>&1"


rule constant_velocity:
    output:
        "predictions/constant_velocity/none/{dataset}/{sequence}.txt",
    input:
        **STORE_POSES_INPUT,
    wildcard_constraints:
        dataset=TEST_DATASETS,
    threads: threads_of("evaluate")
    resources:
        **resources_of("evaluate"),
    log:
        "logs/infer/constant_velocity/{dataset}/{sequence}.log",
    conda:
        ENV
    shell:
        "orbsfm constant-velocity --store {input.store} --out {output} > {log} 2>&1"
