"""cbtools.linkage"""
