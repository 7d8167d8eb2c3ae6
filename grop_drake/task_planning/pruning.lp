% Pruning of pointless plans, loaded after domain.lp by planner.py.
%
% Each rule is switched on by an option/1 fact so that planner.py can relax
% it.  They remove symbolic duplicates and detours; the plans they drop
% differ from kept ones only in the order of same-location manipulations or
% in extra trips to the loading table.
%
% Already impossible by construction in domain.lp: navigating without a
% manipulation (every pair has one), loading an object twice (load needs the
% object on the loading table), loading objects without a goal, putting an
% object anywhere but its goal target, returning to `start'.

% (1) canonical_visit_order: several manipulations during one visit of a
% location (a run of `stay' pairs) happen in increasing object-name order.
% The order of loads while standing still does not change the symbolic state.
:- option(canonical_visit_order), manip(O1,L,T-1), manip(O2,L,T), step(T), O2 < O1.

% (2) greedy_loading: the robot leaves the loading table (drives from a
% loading side to a non-loading location) only when its hand is full or
% nothing that must be moved is left on the loading table.  This forbids
% "load o1, unload o1, go back, load o2" trips when capacity allows carrying
% everything at once.
remaining(T) :- on_table(O,T), needs_move(O).
full(T)      :- capacity(K), held(N,T), N >= K.
:- option(greedy_loading), nav(Src,L,T), Src != L,
   is_loading(Src), not is_loading(L), remaining(T-1), not full(T-1).

% (3) always: during one stay at the loading table (no banquet location in
% between) each loading side is visited at most once.
vstart(L,T) :- nav(Src,L,T), Src != L.
away(T)     :- mloc(L,T), not is_loading(L).
:- vstart(L,T2), is_loading(L), mloc(L,T1), T1 < T2,
   #count{ T : away(T), T1 < T, T < T2 } = 0.
