# broken on purpose: a physical parameter out of range
preset: broken-negative-mass
plant:
  body:
    m1_kg: -3
