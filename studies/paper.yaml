# The paper's two experiments exactly (Luo, Zeeuwe & Eiben; SPEC §5–6):
# 50 + 25·30 = 800 robots per run; with learning, 250 evaluations of 30 s per robot.
name: paper
modes: [evolution, evolution+learning]
repetitions: 10
seed: 0
evolution:
  population_size: 50
  offspring_size: 25
  generations: 30
  mutation_probability: 0.8
  crossover_probability: 0.8
  survivor_selection: tournament
  max_modules: 50
learner:
  population_size: 25
  scaling_factor: 0.5
  crossover_rate: 0.9
  neighbours: 3
  generations: 10
  init_noise: 0.5
simulation:
  time_s: 30.0
  control_hz: 20.0
