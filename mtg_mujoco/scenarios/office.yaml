# Four rooms with a door in each wall between them (scripts/make_domains.py drew office.png,
# 100 x 100 pixels over 20 x 20 m: black = wall, 0.4 m thick; doors 1.6 m wide). The ergodic
# basis is the free space's Laplacian eigenfunctions (the default off the empty rectangle).
# Every other key takes the defaults of docs/method.md (see static.yaml for all of them).
name: office
duration: 300.0
methods: [adaptive, uniform, gaps]

domain:
  kind: map                # rectangle | polygon | map
  file: office.png         # dark = occupied; top row = far edge y = Ly; relative to this file
  size: [20.0, 20.0]       # [Lx, Ly] the image spans [m]

field:
  bumps:                   # one in the north-west room, one in the south-east room
    - {center: [5.0, 15.0], sigma: 2.0, amplitude: 1.0}
    - {center: [15.0, 5.0], sigma: 2.2, amplitude: 1.0}

dynamics:
  backend: mujoco
