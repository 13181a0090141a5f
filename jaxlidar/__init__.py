"""jaxlidar: cooperative multi-LiDAR placement in JAX. ``jaxlidar.make(env_id)`` and the rest of
the registry (:mod:`jaxlidar.registry`) are loaded on first use, so importing a submodule stays cheap."""

_REGISTRY_API = ("make", "register", "registered_environments")


def __getattr__(name):
    if name in _REGISTRY_API:
        from jaxlidar import registry

        return getattr(registry, name)
    raise AttributeError(f"module 'jaxlidar' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_REGISTRY_API))
