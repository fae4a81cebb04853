"""Runtime animation: skeleton, poses, clips, clip bank, blending, animator, IK."""
