base: base.yaml
lambda: [0.1, 0.2]
seed: [0, 1]
