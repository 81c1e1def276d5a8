# Four corridors joined alternately at the east and west ends, with two dead ends
# (scripts/make_domains.py drew maze.png, 100 x 100 pixels over 20 x 20 m: black = wall,
# 0.4 m thick; gaps 1.6 m wide). The cosine basis would draw robots through the walls; the
# default here is the free space's Laplacian eigenfunctions.
name: maze
duration: 300.0
methods: [adaptive, uniform, gaps]

domain:
  kind: map                # rectangle | polygon | map
  file: maze.png           # dark = occupied; top row = far edge y = Ly; relative to this file
  size: [20.0, 20.0]       # [Lx, Ly] the image spans [m]

field:
  bumps:                   # in the first and the last corridor
    - {center: [4.0, 2.5], sigma: 1.5, amplitude: 1.0}
    - {center: [16.0, 17.5], sigma: 1.5, amplitude: 1.0}

dynamics:
  backend: mujoco
