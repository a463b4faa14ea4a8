# `make demo`: the synthetic default with one training seed (3 trainings, not 9), merged over
# config/config.yaml like any --configfile. Its Table I cells are single runs, without a spread:
#   snakemake --cores all demo --configfile config/demo.yaml
training:
  seeds: [0]
