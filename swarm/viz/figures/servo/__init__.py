"""Figures of the single-robot servo laws, one module per law family: ``ground_laws`` (epipolar,
homography, epipoles + homography, 1D trifocal), ``fov`` (the FoV-constrained homography laws),
``visual_memory`` (navigation from a visual memory) and ``six_dof`` (IBVS, PBVS); what they share
is in ``common``."""
