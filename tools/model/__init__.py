"""cbtools.model"""
