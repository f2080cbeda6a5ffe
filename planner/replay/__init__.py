"""The replay layer: forward simulation of planned motions, independent of the NLP."""
