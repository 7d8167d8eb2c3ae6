% The optimising planner's objective (optimizer.py), loaded after domain.lp and
% pruning.lp: the same plans, ranked by clingo itself instead of enumerated.
%
% Every term is an integer weight of one (navigate, manipulate) pair, so the
% objective of a plan is the sum over its pairs (Algorithm 1's tmp_f, tmp_c):
%   unload_w(L,W).         unloading at near location L (e.g. Cst(a^m) - R Fea^t)
%   first_nav_w(L,W).      the first pair's drive, from the initial pose to L
%   nav_w(A,B,W).          every later drive from location A to location B
%   blocked(L).            L has no goal pose: never go there
%   blocked_first(L).      L cannot be reached from the initial pose
%   blocked_edge(A,B).     B cannot be reached from A
%   hpref(A,B,V).          search heuristics only (never change which plans exist
%   hload(O,V).            or their cost): prefer unloading at B next when at A, and
%   hinit_load(O,L,T).     loading O early (higher V first); try the plan of the
%   hinit_unload(O,L,T).   hinit atoms first
% Missing weights are 0 (`stay' pairs and loads are constants of every plan).

#defined unload_w/2.  #defined first_nav_w/2.  #defined nav_w/3.
#defined blocked/1.   #defined blocked_first/1. #defined blocked_edge/2.
#defined hpref/3.      #defined hload/2.
#defined hinit_load/3. #defined hinit_unload/3.

:~ unload(O,L,T), unload_w(L,W). [W@1,O,L,T]
:~ nav(A,B,1), A != B, first_nav_w(B,W). [W@1,A,B,1]
:~ nav(A,B,T), T > 1, A != B, nav_w(A,B,W). [W@1,A,B,T]

:- manip(_,L,_), blocked(L).
:- nav(A,B,1), A != B, blocked_first(B).
:- nav(A,B,T), T > 1, A != B, blocked_edge(A,B).

#heuristic unload(O,B,T) : cand_unload(O,B), robot_at(A,T-1), hpref(A,B,V). [V,true]
#heuristic load(O,L,T) : cand_load(O,L), hload(O,V), step(T). [V,true]
% A complete plan to try first (the greedy tour of optimizer.py), above every other level.
#heuristic load(O,L,T) : hinit_load(O,L,T). [2000,true]
#heuristic unload(O,L,T) : hinit_unload(O,L,T). [2000,true]
