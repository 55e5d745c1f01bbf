"""The F-curve of a keyframed property, on every supported Blender (shared by the add-on tests)."""


def fcurve(obj, data_path):
    """The F-curve of ``data_path`` on ``obj``'s action, or None.

    Blender 4.2 keeps F-curves on ``action.fcurves``; 4.4+ layered actions keep them in the
    channelbag of the object's action slot.

    Parameters
    ----------
    obj : bpy.types.Object
        An object with ``animation_data`` and an action.
    data_path : str
        The animated property's path, such as ``'analytic_surface.minor_radius'``.
    """
    data = obj.animation_data
    action = data.action
    if hasattr(action, "layers") and len(action.layers):
        from bpy_extras import anim_utils

        return anim_utils.action_get_channelbag_for_slot(action, data.action_slot).fcurves.find(
            data_path
        )
    return action.fcurves.find(data_path)
