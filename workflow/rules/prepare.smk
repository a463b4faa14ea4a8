# Native trees -> prepared/{dataset}/{sequence}.zarr (resized frames, K, poses).

# what every prepare rule passes the same way
PREPARE_PARAMS = dict(size=SIZE, interpolation=PREP["interpolation"], compression=PREP.get("compression", "none"))
PREPARE_ARGS = ("--size {params.size} --interpolation {params.interpolation} --compression {params.compression} "
                "--out {output} > {log} 2>&1")


if RAW is not None:

    rule prepare_kitti_raw:
        output:
            directory("prepared/kitti_raw/{date}_drive_{number}_{camera}.zarr"),
        input:
            drive=f"{RAW['root']}/{{date}}/{{date}}_drive_{{number}}_sync",
            calib=f"{RAW['root']}/{{date}}/calib_cam_to_cam.txt",
            src=sources("orbsfm.cli.prepare"),
        params:
            root=lambda w, input: parent(input.calib, 2),
            **PREPARE_PARAMS,
            selection=(
                f"--static-frames {RAW['static_frames']}"
                if RAW["static_frames"]
                else f"--min-speed {RAW['min_speed_mps']}"
            ),
        wildcard_constraints:
            date=r"\d{4}_\d{2}_\d{2}",
            number=r"\d{4}",
            camera=r"0[0-3]",
        threads: threads_of("prepare")
        resources:
            **resources_of("prepare"),
        log:
            "logs/prepare/kitti_raw/{date}_drive_{number}_{camera}.log",
        conda:
            ENV
        shell:
            "orbsfm prepare kitti-raw --root {params.root} --drive {wildcards.date}_drive_{wildcards.number} "
            f"--camera {{wildcards.camera}} {{params.selection}} {PREPARE_ARGS}"


if RAW is not None:

    rule kitti_raw_manifest:
        output:
            "prepared/kitti_raw/manifest.json",
        input:
            stores=expand("prepared/kitti_raw/{drive}_{camera}.zarr", drive=kitti_raw_train_drives(), camera=RAW["cameras"]),
            test_scenes=RAW["test_scenes"],
            mapping=RAW["odometry_mapping"],
            src=sources("orbsfm.cli.prepare"),
        params:
            drives=" ".join(kitti_raw_all_drives()),
            cameras=" ".join(RAW["cameras"]),
            val_fraction=RAW["val_fraction"],
            seed=RAW["split_seed"],
        threads: threads_of("evaluate")
        resources:
            **resources_of("evaluate"),
        log:
            "logs/prepare/kitti_raw/manifest.log",
        conda:
            ENV
        shell:
            "orbsfm manifest --stores {input.stores} --drives {params.drives} --cameras {params.cameras} "
            "--test-scenes {input.test_scenes} --val-fraction {params.val_fraction} --seed {params.seed} "
            "--mapping {input.mapping} --out {output} > {log} 2>&1"


# A test sequence (an odometry sequence, a vKITTI2 scene under one condition) -> its store:
# one rule, the vKITTI2 one the same with its own paths (`use rule`).
if ODO is not None or VK2 is not None:

    rule prepare_kitti_odometry:
        output:
            directory("prepared/kitti_odometry/{sequence}.zarr"),
        input:
            seq=lambda w: f"{ODO['root']}/sequences/{w.sequence}",
            src=sources("orbsfm.cli.prepare"),
        params:
            kind="kitti-odometry",
            where=lambda w, input: f"--root {parent(input.seq, 2)} --sequence {w.sequence}",
            camera=lambda w: ODO["camera"],
            **PREPARE_PARAMS,
        wildcard_constraints:
            sequence=r"\d{2}",
        threads: threads_of("prepare")
        resources:
            **resources_of("prepare"),
        log:
            "logs/prepare/kitti_odometry/{sequence}.log",
        conda:
            ENV
        shell:
            f"orbsfm prepare {{params.kind}} {{params.where}} --camera {{params.camera}} {PREPARE_ARGS}"


if VK2 is not None:

    use rule prepare_kitti_odometry as prepare_vkitti2 with:
        output:
            directory("prepared/vkitti2/Scene{scene}_{condition}.zarr"),
        input:
            scene=f"{VK2['root']}/Scene{{scene}}",
            src=sources("orbsfm.cli.prepare"),
        params:
            kind="vkitti2",
            where=lambda w, input: f"--root {parent(input.scene)} --scene {w.scene} --condition {w.condition}",
            camera=VK2["camera"],
            **PREPARE_PARAMS,
        wildcard_constraints:
            scene=r"\d{2}",
        log:
            "logs/prepare/vkitti2/Scene{scene}_{condition}.log",
