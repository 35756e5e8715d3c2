base: nominal
grid:
  world.current.north: [.nan]
