# broken on purpose: rate_hz must be a number
preset: broken-wrong-type
rate_hz: fast
