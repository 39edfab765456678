"""Physical constants packcli uses in more than one place."""

GRAVITY = 9.81  # m/s2: standard gravity as the decks apply it (fix gravity 9.81)
