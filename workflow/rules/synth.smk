# The embedded synthetic world, rendered in the three native layouts (only when
# the config has a `synthetic` section; real downloads need none of this).
if SYN is not None:
    from orbsfm.synth.rig import derived_seed

    SYN_ROOT = SYN["root"]
    SYN_SIZE = "{}x{}".format(*SYN["native_size"])
    # exposure, sensor noise, suspension (orbsfm/synth/effects.py): one JSON for every layout
    SYN_EFFECTS = json.dumps(SYN.get("effects", {}), sort_keys=True)

    rule synth_kitti_raw_calib:
        output:
            cam=f"{SYN_ROOT}/kitti_raw/{{date}}/calib_cam_to_cam.txt",
            velo=f"{SYN_ROOT}/kitti_raw/{{date}}/calib_velo_to_cam.txt",
            imu=f"{SYN_ROOT}/kitti_raw/{{date}}/calib_imu_to_velo.txt",
        input:
            src=sources("orbsfm.cli.synth"),
        params:
            size=SYN_SIZE,
        threads: threads_of("synth")
        resources:
            **resources_of("synth"),
        log:
            "logs/synth/kitti_raw/{date}_calib.log",
        conda:
            ENV
        shell:
            "orbsfm -q synth kitti-raw-calib --out $(dirname {output.cam}) --size {params.size} > {log} 2>&1"

    rule synth_kitti_raw_drive:
        output:
            directory(f"{SYN_ROOT}/kitti_raw/{{date}}/{{date}}_drive_{{number}}_sync"),
        input:
            src=sources("orbsfm.cli.synth"),
        params:
            seed=lambda w: derived_seed(SYN["seed"], "kitti_raw", f"{w.date}_drive_{w.number}"),
            frames=SYN["kitti_raw"]["frames"],
            size=SYN_SIZE,
            effects=SYN_EFFECTS,
            cameras=" ".join(str(int(c)) for c in RAW["cameras"]),
        wildcard_constraints:
            date=r"\d{4}_\d{2}_\d{2}",
            number=r"\d{4}",
        threads: threads_of("synth")
        resources:
            **resources_of("synth"),
        log:
            "logs/synth/kitti_raw/{date}_drive_{number}.log",
        conda:
            ENV
        shell:
            "orbsfm synth kitti-raw-drive --out {output} --seed {params.seed} "
            "--frames {params.frames} --size {params.size} --cameras {params.cameras} --effects {params.effects:q} > {log} 2>&1"

    rule synth_kitti_odometry:
        output:
            seq=directory(f"{SYN_ROOT}/kitti_odometry/sequences/{{sequence}}"),
            poses=f"{SYN_ROOT}/kitti_odometry/poses/{{sequence}}.txt",
        input:
            src=sources("orbsfm.cli.synth"),
        params:
            root=lambda w, output: parent(output.seq, 2),
            seed=lambda w: derived_seed(SYN["seed"], "kitti_odometry", w.sequence),
            frames=SYN["kitti_odometry"]["frames"],
            size=SYN_SIZE,
            effects=SYN_EFFECTS,
        threads: threads_of("synth")
        resources:
            **resources_of("synth"),
        log:
            "logs/synth/kitti_odometry/{sequence}.log",
        conda:
            ENV
        shell:
            "orbsfm synth kitti-odometry --root {params.root} --sequence {wildcards.sequence} "
            "--seed {params.seed} --frames {params.frames} --size {params.size} --effects {params.effects:q} > {log} 2>&1"

    rule synth_vkitti2:
        output:
            directory(f"{SYN_ROOT}/vkitti2/Scene{{scene}}"),
        input:
            src=sources("orbsfm.cli.synth"),
        params:
            seed=lambda w: derived_seed(SYN["seed"], "vkitti2", w.scene),
            frames=SYN["vkitti2"]["frames"],
            size=SYN_SIZE,
            effects=SYN_EFFECTS,
            conditions=" ".join(SYN["vkitti2"]["conditions"]),
        threads: threads_of("synth")
        resources:
            **resources_of("synth"),
        log:
            "logs/synth/vkitti2/Scene{scene}.log",
        conda:
            ENV
        shell:
            "orbsfm synth vkitti2 --out {output} --conditions {params.conditions} --seed {params.seed} "
            "--frames {params.frames} --size {params.size} --effects {params.effects:q} > {log} 2>&1"
