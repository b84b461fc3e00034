!!python/object/apply:collections.OrderedDict
- - - algo
    - sacd
  - - env
    - span_parallel_v0
  - - env_kwargs
    - categories:
        easy:
        - 1
        - 2
        hard:
        - 3
        - 5
      gap_range:
      - 1
      - 5
  - - marl
    - distil
  - - n_timesteps
    - 20000
  - - seed
    - 0
  - - teacher
    - zoo/trained_agents/sacd/Span-v0_4/Span-v0.zip
