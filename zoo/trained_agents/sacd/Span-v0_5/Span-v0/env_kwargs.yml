categories:
  easy:
  - 1
  - 2
  hard:
  - 3
  - 5
gap_range:
- 1
- 5
