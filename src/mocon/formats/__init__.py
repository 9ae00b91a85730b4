"""Readers and writers of motion and keypoint files, all producing or consuming the records.

``deepmimic`` (the DeepMimic clips in the pybullet wheel), ``bvh`` (BVH through ``bvhio``), ``keypoints``
(AlphaPose / OpenPose / COCO keypoint JSON and our ``kp.json``) and ``retarget`` (the shared maths that
carries a source skeleton's rotations onto the SMPL 24-joint tree). AMASS npz is read by
:meth:`mocon.motion.Motion.load`.
"""
