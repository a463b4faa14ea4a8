# stores + manifest -> models/{run}/ (checkpoints, loss log, resolved options).
# Work state lives in models/{run}/train/ (not an output), so a killed job
# resumes from its latest checkpoint; the finished files are protected. Runs under
# `imported:` take the authors' released weights instead (rule import_checkpoint).
if "training" in config and RAW is not None:

    rule train:
        output:
            best=protected("models/{run}/checkpoint_best.pt"),
            latest=protected("models/{run}/checkpoint_latest.pt"),
            log=protected("models/{run}/log.csv"),
            config=protected("models/{run}/config.yaml"),
        input:
            manifest="prepared/kitti_raw/manifest.json",
            prepared=kitti_raw_training_stores("prepared"),
            orb=lambda w: kitti_raw_training_stores("orb") if run_uses_orb(w.run) else [],
            src=sources("orbsfm.cli.train"),
        params:
            options=lambda w: run_options(w.run),
            prepared_dir=lambda w, input: parent(input.manifest),
            orb_dir=lambda w, input: parent(input.orb[0]) if input.orb else "none",
            out=lambda w, output: parent(output.best),
        wildcard_constraints:
            run="|".join(TRAINING_RUNS),
        threads: threads_of("train")
        priority: 1  # trainings before the adaptations of finished runs: they are the critical path
        resources:
            **resources_of("train"),
        log:
            "logs/train/{run}.log",
        conda:
            ENV
        shell:
            "orbsfm train --manifest {input.manifest} --prepared-dir {params.prepared_dir} "
            "--orb-dir {params.orb_dir} --options {params.options:q} --out {params.out} "
            "--threads {threads} > {log} 2>&1"


rule import_checkpoint:
    output:
        best=protected("models/{run}/checkpoint_best.pt"),
        latest=protected("models/{run}/checkpoint_latest.pt"),
        config=protected("models/{run}/config.yaml"),
    input:
        pose=lambda w: IMPORTED[w.run]["pose"],
        disp=lambda w: IMPORTED[w.run]["disp"],
        src=sources("orbsfm.cli.released"),
    params:
        posenet=lambda w: imported_networks(IMPORTED[w.run])["posenet"],
        depth_encoder=lambda w: imported_networks(IMPORTED[w.run])["depth_encoder"],
        out=lambda w, output: parent(output.best),
    wildcard_constraints:
        run="|".join(IMPORTED) or "no-imported-run",
    threads: threads_of("evaluate")
    resources:
        **resources_of("evaluate"),
    log:
        "logs/train/{run}.import.log",
    conda:
        ENV
    shell:
        "orbsfm import-checkpoint --pose {input.pose} --disp {input.disp} --posenet {params.posenet} "
        "--depth-encoder {params.depth_encoder} --out {params.out} > {log} 2>&1"
