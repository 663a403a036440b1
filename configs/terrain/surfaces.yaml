# Surfaces written by hand: a low step and a raised platform with a bar to hold, and a box in the
# way. Patches are convex polygons (corners counter-clockwise seen from above) or boxes (a top
# centre and a size); bars run from one point to another.
format: 1
type: surfaces
ground:
  friction: 0.8
surfaces:
  - {type: box, name: step, center: [0.7, 0.0, 0.12], size: [0.5, 0.8]}
  - {type: patch, name: platform, corners: [[1.0, -0.5, 0.24], [1.8, -0.5, 0.24], [1.8, 0.5, 0.24], [1.0, 0.5, 0.24]], thickness: 0.24}
  - {type: bar, name: bar, from: [1.1, 0.55, 0.9], to: [1.8, 0.55, 1.2], radius: 0.02}
obstacles:
  - {name: crate, center: [0.5, -0.9], size: [0.4, 0.4, 0.6]}
goal:
  surface: platform
  x: 1.4
  y: 0.0
  tolerance: 0.2
