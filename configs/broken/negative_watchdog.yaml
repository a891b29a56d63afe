# broken on purpose: a safety setting out of range
preset: broken-negative-watchdog
bridge:
  watchdog_ms: -3
