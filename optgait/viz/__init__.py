"""Views of a solved walk: a 3-D replay in the browser and an animated GIF.

They read an output directory only (:func:`optgait.viz.motion.load_motion`) and never solve.
"""
