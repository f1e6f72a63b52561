base: base.yaml
extra:
  - {!lgor: [0.3]}
axes:
  agent.hidden: [[32, 32]]
