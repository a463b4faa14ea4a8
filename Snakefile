# orbsfm: ORB-SfMLearner from raw KITTI (or the embedded synthetic world) to tables.
#   snakemake --cores all                              # synthetic default
#   snakemake --cores all --configfile config/kitti.yaml
from snakemake.utils import min_version

min_version("9.0")


configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/synth.smk"
include: "workflow/rules/prepare.smk"
include: "workflow/rules/orb.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/infer.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/tables.smk"
include: "workflow/rules/figures.smk"


rule all:
    input:
        prepared_stores(),
        "prepared/kitti_raw/manifest.json",
        orb_stores(),
        table_targets(),
        trajectory_figures(),
        attention_figures(),
    default_target: True


# `make demo`: Table I and the top view of each of its routes.
rule demo:
    input:
        "results/table1.csv",
        trajectory_figures(["table1"]),
