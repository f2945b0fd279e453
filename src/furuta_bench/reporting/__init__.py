"""What is made from saved results, never from a live run: the web pages, the comparison of two folders,
plots, rerun recordings and videos.
"""
