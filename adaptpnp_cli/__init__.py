"""Entry points above the services: the `adaptpnp` command, embedded mode, the process supervisor and the
benchmark runners. They compose the services; nothing imports them."""
