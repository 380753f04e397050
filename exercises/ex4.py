"""Exercise 4: novelty, quality and two kinds of mixing.  Check: python -m exercises.check 4

Three instances as in the paper's Fig. 1(b): N = (0.1, 0.5, 0.6), Qu = (-40, -50, -90);
temperatures rho_N = 0.1, rho_Qu = 10, and rho = 10 in eq. (18).  Predict first, then
check: the checker keeps your first complete predictions in exercises/ex4_predictions.json
(they are what is graded) and only then says which answers are wrong.  Then compute
with weights.py.
"""
# The index (0, 1 or 2) of the instance with the largest weight under eq. (15) "novelty",
# eq. (17) "quality", eq. (18) as printed "literal", and the authors' "product" rule.
LARGEST = dict(novelty=None, quality=None, literal=None, product=None)

# Doubling w_j in eq. (13) changes the update by a multiple of eps_j: "towards" (+eps_j)
# or "away" (-eps_j)?  With f = the raw (negative) returns, and with f = the rank utility.
RAISING_W = dict(raw_return=None, rank_utility=None)
