base: base.yaml
set:
  run.max_steps: 100
axes:
  "a.": [".."]
