# Stress cases for the cloth. Its load is the wind's drag, which grows with the square of
# the speed: speeds x sqrt(3) and x sqrt(10) give 3 x and 10 x the training forces.
loads_3x:
  scale: {wind.speed: 1.7320508}
loads_10x:
  scale: {wind.speed: 3.1622777}
stiffer_material:
  scale: {material.stretch_stiffness: 10.0, material.bending_stiffness: 10.0}
undamped:
  set: {damping.mass: 0.0, damping.stiffness: 0.0}
