# Monte Carlo over the noise seed only: the default campaign 20 times, each with its own derived
# seed (the faults stay as they are; every random process of sensors and faults changes).
name: seeds_monte_carlo
description: default campaign, 20 derived seeds
base: ../campaigns/default.yaml
seed: 1
replicates: 20
