"""Analysis of tuned loops: tracking metrics, stability and the margins of the linearised joints."""
