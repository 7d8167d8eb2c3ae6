% GROP task-planning domain (Zhang et al., Section III), read by planner.py.
%
% A plan is a sequence of (navigate, manipulate) PAIRS, one pair per step
% T = 1..H.  Step T holds exactly one manipulation (load/3 or unload/3) at a
% location L, and the navigation of that pair is implied: the robot drives from
% wherever it stood after step T-1 to L.  When it already stands at L the
% navigation is the no-op `stay' (Src = L), so several loads at the same
% loading side need no fake navigation.  Steps are used without gaps
% (1..N with N =< H); steps after N are idle.
%
% Input facts (written by planner.py; all names are clingo strings):
%   horizon(H).                 number of pair slots
%   object(O).                  every object in the scene
%   target(G).                  every target position on the banquet table
%   side(S).                    banquet-table side (e.g. "south", "north")
%   loading_side(S).            loading-table side (e.g. "south", "east")
%   forbidden(G,S).             banquet side S near target G is blocked
%   robot_start(L).             initial robot location (a location term)
%   init_table(O). init_inhand(O). init_at(O,G).     initial state
%   goal_at(O,G). goal_inhand(O).                    goals
%   capacity(K).                optional; absent = unlimited
%   complete_graph.             any two distinct locations are connected
%   connected(L1,L2).           otherwise: undirected navigation edges
%
% Location terms:  start | loading(S) | near(G,S)
%
% Output (#show):  nav(Src,Dst,T)  and  load(O,L,T) | unload(O,L,T).

#defined horizon/1.      #defined object/1.     #defined target/1.
#defined side/1.         #defined loading_side/1.
#defined forbidden/2.    #defined robot_start/1.
#defined init_table/1.   #defined init_inhand/1. #defined init_at/2.
#defined goal_at/2.      #defined goal_inhand/1.
#defined capacity/1.     #defined complete_graph/0. #defined connected/2.
#defined option/1.

step(1..H) :- horizon(H).
time(0).
time(T) :- step(T).

% ---- locations -------------------------------------------------------------
is_loading(loading(S)) :- loading_side(S).
% Only sides near targets somebody must reach are generated.
is_near(near(G,S)) :- goal_at(_,G), side(S), not forbidden(G,S).
loc(L) :- is_loading(L).
loc(L) :- is_near(L).
loc(L) :- robot_start(L).

edge(L1,L2) :- complete_graph, loc(L1), loc(L2), L1 != L2.
edge(L1,L2) :- connected(L1,L2).
edge(L2,L1) :- connected(L1,L2).

% ---- which objects must be handled ----------------------------------------
needs_move(O) :- goal_at(O,G), not init_at(O,G).
needs_move(O) :- goal_inhand(O), not init_inhand(O).

cand_load(O,L)   :- needs_move(O), init_table(O), is_loading(L).
cand_unload(O,L) :- needs_move(O), goal_at(O,G), is_near(L), L = near(G,_).

% ---- initial state ---------------------------------------------------------
robot_at(L,0) :- robot_start(L).
on_table(O,0) :- init_table(O).
inhand(O,0)   :- init_inhand(O).
at(O,G,0)     :- init_at(O,G).

% ---- one manipulation per step, no gaps ------------------------------------
{ load(O,L,T) : cand_load(O,L) ; unload(O,L,T) : cand_unload(O,L) } 1 :- step(T).

manip(O,L,T) :- load(O,L,T).
manip(O,L,T) :- unload(O,L,T).
active(T) :- manip(_,_,T).
mloc(L,T) :- manip(_,L,T).
:- active(T), T > 1, not active(T-1).

% The navigation half of the pair (Src = L means `stay').
nav(Src,L,T) :- mloc(L,T), robot_at(Src,T-1).
:- nav(Src,L,T), Src != L, not edge(Src,L).

% ---- preconditions ---------------------------------------------------------
:- load(O,_,T), not on_table(O,T-1).
:- unload(O,_,T), not inhand(O,T-1).

% ---- effects and frame axioms ---------------------------------------------
robot_at(L,T) :- mloc(L,T).
robot_at(L,T) :- robot_at(L,T-1), step(T), not active(T).

on_table(O,T) :- on_table(O,T-1), step(T), not load(O,_,T).
inhand(O,T)   :- load(O,_,T).
inhand(O,T)   :- inhand(O,T-1), step(T), not unload(O,_,T).
at(O,G,T)     :- unload(O,_,T), goal_at(O,G).
at(O,G,T)     :- at(O,G,T-1), step(T).

held(N,T) :- time(T), N = #count{ O : inhand(O,T) }.
:- capacity(K), held(N,T), N > K.

% ---- goals ----------------------------------------------------------------
:- goal_at(O,G), horizon(H), not at(O,G,H).
:- goal_inhand(O), horizon(H), not inhand(O,H).

#show nav/3.
#show load/3.
#show unload/3.
