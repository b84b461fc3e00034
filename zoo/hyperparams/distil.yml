# sb3-span-train --marl distil --teacher MODEL.zip: DAgger from a centralised model into one policy for both arms
# (sb3_span.marl.TeacherDistillation; docs/decentralised.md). The student copies the teacher's architecture
# (policy_kwargs) and starts from scratch (init_from_teacher: true copies its features extractor and hidden layers).
# n_timesteps counts joint steps of span_parallel_v0; with the experiment-1 teachers at 100,000 steps the whole
# budget is 120,000 steps, under the paper's ~136,000.
span_parallel_v0:
  n_timesteps: 20000
  env_kwargs: "dict(gap_range=(1, 5), categories={'easy': (1, 2), 'hard': (3, 5)})"
  steps_per_iteration: 2000
  gradient_steps: 300
  batch_size: 256
  learning_rate: !!float 1e-3
  beta_decay: 0.5
  teacher_sampling: true
  init_from_teacher: false
