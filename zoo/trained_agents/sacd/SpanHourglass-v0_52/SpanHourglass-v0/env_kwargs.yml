live_load:
  force: 8
