# NL1: the same family with 200 ms of history (Chapter 3, Table 3.1).
name: nl1
history: 80
hidden: [200, 200, 100, 100, 50, 25, 12, 6]
negative_slope: 0.01
rate_hz: 400
