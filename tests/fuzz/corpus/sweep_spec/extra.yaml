base: base.yaml
algorithm: [mbo, sac]
extra:
  - {algorithm: [wm_sac], lambda: [0.3]}
axes:
  agent.hidden: [[32, 32]]
