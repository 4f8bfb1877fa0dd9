# A laptop-sized version of both experiments: a few minutes on 2 cores.
# 12 + 6·4 = 36 robots per run; with learning, 8 + 2·8 = 24 evaluations of 8 s per robot.
name: quick
modes: [evolution, evolution+learning]
repetitions: 1
seed: 0
evolution:
  population_size: 12
  offspring_size: 6
  generations: 4
learner:
  population_size: 8
  generations: 3
simulation:
  time_s: 8.0
