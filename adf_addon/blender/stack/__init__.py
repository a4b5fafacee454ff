"""An object's ADF operation stack in Blender: its stored steps, the panel, the operators and the live draw.

``props.py`` the stored steps (on the Object, like modifiers); ``resolve.py`` the steps and the operands' stored
ADFs and packs turned into a :class:`adf_addon.fields.stack.Stack`; ``ops.py`` add / remove / move / apply;
``panel.py`` the sub-panel; ``overlay.py`` the stack tracer in the viewport.
"""
