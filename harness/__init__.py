"""The C harness: vectors and closed-loop runs written by Python, judged by a C program."""
