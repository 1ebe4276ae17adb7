"""cbtools.can"""
