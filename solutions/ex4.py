"""Exercise 4, reference answer: novelty, quality and two kinds of mixing.

N = (0.1, 0.5, 0.6), Qu = (-40, -50, -90), rho_N = 0.1, rho_Qu = 10, rho = 10 in eq. (18):
  eq. (15)  N / rho_N            = (1, 5, 6)            -> instance 2
  eq. (17)  Qu / rho_Qu          = (-4, -5, -9)         -> instance 0
  eq. (18)  N Qu / rho           = (-0.4, -2.5, -5.4)   -> instance 0
  product   N / rho_N + Qu / rho_Qu = (-3, 0, -3)       -> instance 1
Doubling w_j adds w_j f_j eps_j / (m sigma) to the update: along -eps_j when f_j < 0 (a
raw navigation return), along +eps_j when f_j > 0 (every rank utility is > 0).
"""
LARGEST = dict(novelty=2, quality=0, literal=0, product=1)

RAISING_W = dict(raw_return="away", rank_utility="towards")
