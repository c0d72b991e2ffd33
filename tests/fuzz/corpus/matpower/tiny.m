function mpc = tiny
% a two-bus case with costs and names
mpc.version = '2';
mpc.baseMVA = 100;
mpc.bus = [
	1	3	0	0	0	0	1	1	0	230	1	1.1	0.9;
	7	1	50	10	0	0	1	1	0	230	1	1.1	0.9;
];
mpc.gen = [
	1	50	0	99	-99	1	100	1	100	0;
	7	0	0	Inf	-Inf	1	100	1	Inf	0;
];
mpc.branch = [
	1	7	0.01	0.1	0	Inf	0	0	0	0	1	-360	360; % rated Inf
];
mpc.gencost = [
	2	0	0	3	0.01	20	0;
	1	0	0	2	0	0	100	2000;
];
mpc.gen_name = {'g1'; 'g7'};
mpc.genfuel = {'coal'; 'wind'};
