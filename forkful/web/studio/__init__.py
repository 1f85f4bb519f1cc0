"""The viser 3D teaching studio. Scene parts are classes that take the viser server
explicitly, with ``update_*()`` and ``remove()``, as viser's ``ViserUrdf`` does."""
