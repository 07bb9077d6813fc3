"""Physical constants shared by every part of leafspring (one definition each)."""

GRAVITY = 9.80665  # [m/s^2] standard gravity (ISO 80000-3): preload mass m = P / g, the wagon's weights
