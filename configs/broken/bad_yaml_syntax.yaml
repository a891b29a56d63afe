# broken on purpose (hil bench --reliability, bad-configuration campaign): unclosed flow mapping
preset: broken-syntax
bridge: {watchdog_ms: 5
rate_hz: 1000
