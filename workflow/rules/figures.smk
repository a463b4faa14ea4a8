# predictions -> results/figures/trajectories/{dataset}/{sequence}.png (top view,
# every table method aligned as evaluated; the paper's Fig. 6), and the attention
# run -> results/figures/attention/{dataset}/{sequence}.png (Figs. 4 and 5).


rule plot_trajectories:
    output:
        report("results/figures/trajectories/{dataset}/{sequence}.png",
               caption="../report/trajectories.rst", category="Trajectories", subcategory="{dataset}"),
    input:
        gt=ground_truth_file,
        preds=lambda w: [c["prediction"] for c in trajectory_cells(w.dataset, w.sequence)],
        src=sources("orbsfm.cli.figures"),
    params:
        preds=lambda w: " ".join(shlex.quote(f"{c['method']}={c['prediction']}")
                                 for c in trajectory_cells(w.dataset, w.sequence)),
        align=EVAL["align"],
    threads: threads_of("figures")
    resources:
        **resources_of("figures"),
    log:
        "logs/figures/trajectories/{dataset}/{sequence}.log",
    conda:
        ENV
    shell:
        "orbsfm plot-trajectories --gt {input.gt} --pred {params.preds} --align {params.align} "
        "--title '{wildcards.dataset} {wildcards.sequence}' --out {output} > {log} 2>&1"


rule plot_attention:
    output:
        report("results/figures/attention/{dataset}/{sequence}.png",
               caption="../report/attention.rst", category="Attention"),
    input:
        checkpoint=lambda w: f"models/{FIG_ATT_RUN}/checkpoint_best.pt",
        store="prepared/{dataset}/{sequence}.zarr",
        orb=f"orb/{ORB_ID}/{{dataset}}/{{sequence}}.zarr",
        src=sources("orbsfm.cli.figures"),
    params:
        frames=" ".join(str(n) for n in FIG_ATT["frames"]) if FIG_ATT else "",
        intervals=" ".join(str(k) for k in FIG_ATT["intervals"]) if FIG_ATT else "",
    threads: threads_of("figures")
    resources:
        **resources_of("figures"),
    log:
        "logs/figures/attention/{dataset}/{sequence}.log",
    conda:
        ENV
    shell:
        "orbsfm plot-attention --checkpoint {input.checkpoint} --store {input.store} --orb {input.orb} "
        "--frames {params.frames} --intervals {params.intervals} --threads {threads} "
        "--title '{wildcards.dataset} {wildcards.sequence}' --out {output} > {log} 2>&1"
