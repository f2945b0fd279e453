"""What is made from saved result folders, never from a live run: the static web pages (one per folder and per
episode), the comparison of two folders, and the shared page pieces.
"""
