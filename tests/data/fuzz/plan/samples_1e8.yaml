base: nominal
samples:
  count: 100000000
  vary:
    world.current.north: {uniform: [0, 0.2]}
