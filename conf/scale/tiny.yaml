# Seconds-scale sizes for the test suite.
name: tiny
