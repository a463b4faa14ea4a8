# prepared/{dataset}/{sequence}.zarr -> orb/{orb_id}/{dataset}/{sequence}.zarr
# Only ORB parameters reach this rule, so a training or split change never
# schedules it; a new ORB parameter makes a new orb_id folder beside the old one.


rule orb:
    output:
        directory("orb/{orb_id}/{dataset}/{sequence}.zarr"),
    input:
        store="prepared/{dataset}/{sequence}.zarr",
        src=sources("orbsfm.cli.orb"),
    params:
        orb=" ".join(
            [
                f"--nfeatures {ORB.nfeatures} --scale-factor {ORB.scale_factor} --nlevels {ORB.nlevels}",
                f"--edge-threshold {ORB.edge_threshold} --first-level {ORB.first_level} --wta-k {ORB.wta_k}",
                f"--score-type {ORB.score_type} --patch-size {ORB.patch_size}",
                f"--fast-threshold {ORB.fast_threshold} --gray {ORB.gray}",
            ]
        ),
    wildcard_constraints:
        orb_id=ORB_ID,
        dataset="kitti_raw|kitti_odometry|vkitti2",
    threads: threads_of("orb")
    resources:
        **resources_of("orb"),
    log:
        "logs/orb/{orb_id}/{dataset}/{sequence}.log",
    conda:
        ENV
    shell:
        "orbsfm orb --store {input.store} --out {output} --orb-id {wildcards.orb_id} "
        "--threads {threads} {params.orb} > {log} 2>&1"
