"""Blender app handlers added once on register and removed on unregister.

The modules that follow Blender's data (:mod:`.animation`, :mod:`.boolean`, :mod:`.edit_guard`)
each keep a tuple of ``(handler list, function)`` pairs, such as
``(bpy.app.handlers.load_post, on_load_post)``, and pass it here.
"""


def add_handlers(pairs):
    """Append each function to its handler list unless it is there already.

    Parameters
    ----------
    pairs : iterable of (list, callable)
        ``(bpy.app.handlers.<event>, function)`` pairs.
    """
    for handlers, handler in pairs:
        if handler not in handlers:
            handlers.append(handler)


def remove_handlers(pairs):
    """Remove each function from its handler list where it is.

    Blender 4.2 crashes at exit if one is left.

    Parameters
    ----------
    pairs : iterable of (list, callable)
        The pairs given to :func:`add_handlers`.
    """
    for handlers, handler in pairs:
        if handler in handlers:
            handlers.remove(handler)
