# A fixed ladder ending on a landing (as the DRC ladder task): the rails run on above the landing,
# and the climb ends standing on it.
format: 1
type: ladder
ladder:
  rungs: 4                  # rungs below the landing; the landing sits where a fifth would be
  spacing: 0.30             # [m]
  first_height: 0.30        # [m]
  inclination_deg: 75.0     # [deg]
  rung_radius: 0.02         # [m]
  width: 0.60               # [m]
  distance: 0.35            # [m]
  uneven: 0.05              # per-rung height offsets drawn from the seed [m]
  friction: 0.8
  landing:
    depth: 1.0              # [m]
    width: 1.2              # [m]
    rail_extension: 1.1     # the rails' height above the landing [m]
ground:
  friction: 0.8
