# broken on purpose: a typo in a key (watchdog_msec for watchdog_ms) must not be ignored
preset: broken-unknown-key
bridge:
  watchdog_msec: 5
