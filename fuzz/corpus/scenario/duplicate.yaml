motion:
  kind: random
  kind: drinking
