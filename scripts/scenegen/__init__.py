"""Procedural annotated scene datasets for scenegrammar (issue 4; paper Sec. 6.1).

Modules, in data-flow order:
    vocabulary  label trees of docs/vocabulary.md as data, look-alike pairs, colours
    parts       primitive parts (box, cylinder, frustum, ellipsoid) and their splitting
    objects     per-label object builders with design families; the `hard` shared distributions
    layouts     group layouts (the spatial rules inside each functional group)
    rooms       room sizing, collision-free placement, leaf-count targets
    variants    clean / overseg / raw twin / instanced stages
    realistic   the realistic variant: meshes by material, objects of many meshes, clutter
                labeled `unknown`, architecture, back-faces, floating objects; the study corner
    usdwrite    writing .usda (metres Z-up or centimetres Y-up), byte-stable
    datasets    dataset specs, manifests, statistics
    lookalike   the bounding-box classifier check of the look-alike pairs
    plan        plan-view PNGs coloured by label
    __main__    the command line
"""
