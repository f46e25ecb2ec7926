# Invalid YAML: unclosed flow sequence.
arm:
  radius: [0.045, 0.038
vein:
  radius: 0.003
