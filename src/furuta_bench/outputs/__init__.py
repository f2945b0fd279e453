"""What one finished episode's trajectory is turned into: a PNG of its signals, a rerun recording, an MP4 video
(and the headless-GL choice the renderer needs). Made by the episode pipeline and by the reports, from saved
trajectories only.
"""
