2
a.png 0 0 1
b.png 0.5 0.1 0.8
