gap_range:
- 1
- 12
