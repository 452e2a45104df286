"""The real-time side: clock, fixed-frame loop, bus I/O, sd_notify, the daemon."""
