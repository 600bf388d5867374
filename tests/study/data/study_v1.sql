BEGIN TRANSACTION;
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
INSERT INTO "meta" VALUES('schema_version','1');
CREATE TABLE participants (
    id TEXT PRIMARY KEY,                -- pseudonymous id, never a name
    access_key TEXT NOT NULL UNIQUE,    -- what the participant page presents
    created_at REAL NOT NULL
);
INSERT INTO "participants" VALUES('P-C1EEE384','oOGMEl7d3Pf7SYSM',1700000000.0);
INSERT INTO "participants" VALUES('P-E56C536E','-_7cv4OJfRbvrhDP',1700000010.5);
CREATE TABLE puzzles (
    id TEXT PRIMARY KEY,
    name TEXT NOT NULL,
    kind TEXT NOT NULL,
    size INTEGER NOT NULL,
    definition TEXT NOT NULL
);
INSERT INTO "puzzles" VALUES('puzzle-1','Puzzle one','study',3,'{"id":"puzzle-1","name":"Puzzle one","kind":"study","size":3,"slots":["A","B","C"],"cubes":[{"name":"red","colour":"#d62728","slot":"C"},{"name":"blue","colour":"#1f77b4","slot":"A"},{"name":"green","colour":"#2ca02c","slot":"B"}],"slot_positions":{"A":[55.0,70.0],"B":[115.0,70.0],"C":[175.0,70.0]},"board":{"width_mm":230.0,"height_mm":140.0}}');
INSERT INTO "puzzles" VALUES('puzzle-2','Puzzle two','study',2,'{"id":"puzzle-2","name":"Puzzle two","kind":"study","size":2,"slots":["A","B"],"cubes":[{"name":"orange","colour":"#ff7f0e","slot":"A"},{"name":"blue","colour":"#1f77b4","slot":"B"}],"slot_positions":{"A":[85.0,70.0],"B":[145.0,70.0]},"board":{"width_mm":230.0,"height_mm":140.0}}');
INSERT INTO "puzzles" VALUES('puzzle-3','Puzzle three','study',3,'{"id":"puzzle-3","name":"Puzzle three","kind":"study","size":3,"slots":["A","B","C"],"cubes":[{"name":"yellow","colour":"#e6b800","slot":"B"},{"name":"red","colour":"#d62728","slot":"C"},{"name":"purple","colour":"#9467bd","slot":"A"}],"slot_positions":{"A":[55.0,70.0],"B":[115.0,70.0],"C":[175.0,70.0]},"board":{"width_mm":230.0,"height_mm":140.0}}');
INSERT INTO "puzzles" VALUES('puzzle-4','Puzzle four','study',4,'{"id":"puzzle-4","name":"Puzzle four","kind":"study","size":4,"slots":["A","B","C","D"],"cubes":[{"name":"red","colour":"#d62728","slot":"D"},{"name":"blue","colour":"#1f77b4","slot":"B"},{"name":"green","colour":"#2ca02c","slot":"A"},{"name":"yellow","colour":"#e6b800","slot":"C"}],"slot_positions":{"A":[85.0,100.0],"B":[145.0,100.0],"C":[85.0,40.0],"D":[145.0,40.0]},"board":{"width_mm":230.0,"height_mm":140.0}}');
INSERT INTO "puzzles" VALUES('puzzle-5','Puzzle five','study',5,'{"id":"puzzle-5","name":"Puzzle five","kind":"study","size":5,"slots":["A","B","C","D","E"],"cubes":[{"name":"red","colour":"#d62728","slot":"C"},{"name":"blue","colour":"#1f77b4","slot":"E"},{"name":"green","colour":"#2ca02c","slot":"A"},{"name":"yellow","colour":"#e6b800","slot":"D"},{"name":"purple","colour":"#9467bd","slot":"B"}],"slot_positions":{"A":[55.0,100.0],"B":[115.0,100.0],"C":[175.0,100.0],"D":[85.0,40.0],"E":[145.0,40.0]},"board":{"width_mm":230.0,"height_mm":140.0}}');
INSERT INTO "puzzles" VALUES('training-1','Training one','training',2,'{"id":"training-1","name":"Training one","kind":"training","size":2,"slots":["A","B"],"cubes":[{"name":"red","colour":"#d62728","slot":"B"},{"name":"blue","colour":"#1f77b4","slot":"A"}],"slot_positions":{"A":[85.0,70.0],"B":[145.0,70.0]},"board":{"width_mm":230.0,"height_mm":140.0}}');
INSERT INTO "puzzles" VALUES('training-2','Training two','training',3,'{"id":"training-2","name":"Training two","kind":"training","size":3,"slots":["A","B","C"],"cubes":[{"name":"green","colour":"#2ca02c","slot":"C"},{"name":"yellow","colour":"#e6b800","slot":"A"},{"name":"purple","colour":"#9467bd","slot":"B"}],"slot_positions":{"A":[55.0,70.0],"B":[115.0,70.0],"C":[175.0,70.0]},"board":{"width_mm":230.0,"height_mm":140.0}}');
CREATE TABLE sessions (
    id TEXT PRIMARY KEY,
    participant_id TEXT NOT NULL REFERENCES participants(id),
    position INTEGER NOT NULL,          -- order in the participant's protocol, from 1
    kind TEXT NOT NULL,                 -- training or study
    puzzle_id TEXT NOT NULL REFERENCES puzzles(id),
    puzzle TEXT NOT NULL,               -- the puzzle definition as played (JSON)
    case_name TEXT NOT NULL,            -- C1, C2 or C3
    i1 REAL, i2 REAL,                   -- the human model, for C3
    human_times TEXT NOT NULL,          -- JSON [g, w, b] accounted seconds
    robot_times TEXT NOT NULL,          -- JSON [g, w, c] accounted seconds
    turn_limit_s REAL NOT NULL,         -- a turn not played in time is a pass
    robot_delay_s REAL,                 -- seconds before the answer is shown; NULL: the robot's time
    status TEXT NOT NULL CHECK (status IN ('pending', 'active', 'finished')),
    board TEXT NOT NULL,                -- JSON [[slot, cube], ...] after the last turn
    created_at REAL NOT NULL,
    started_at REAL,
    finished_at REAL,
    human_turn_started_at REAL,         -- when the current human turn's clock started
    resumes INTEGER NOT NULL DEFAULT 0,
    UNIQUE (participant_id, position)
);
INSERT INTO "sessions" VALUES('S-A4E9AF9058B2','P-C1EEE384',1,'study','puzzle-2','{"id":"puzzle-2","name":"Puzzle two","kind":"study","size":2,"slots":["A","B"],"cubes":[{"name":"orange","colour":"#ff7f0e","slot":"A"},{"name":"blue","colour":"#1f77b4","slot":"B"}],"slot_positions":{"A":[85.0,70.0],"B":[145.0,70.0]},"board":{"width_mm":230.0,"height_mm":140.0}}','C2',NULL,NULL,'[20.0,0.0,20.0]','[60.0,20.0,60.0]',20.0,0.0,'finished','[["A","orange"],["B","blue"]]',1700000000.0,1700000000.0,1700000010.5,NULL,0);
INSERT INTO "sessions" VALUES('S-E64816280DD8','P-E56C536E',1,'training','training-1','{"id":"training-1","name":"Training one","kind":"training","size":2,"slots":["A","B"],"cubes":[{"name":"red","colour":"#d62728","slot":"B"},{"name":"blue","colour":"#1f77b4","slot":"A"}],"slot_positions":{"A":[85.0,70.0],"B":[145.0,70.0]},"board":{"width_mm":230.0,"height_mm":140.0}}','C3',0.6,0.2,'[20.0,0.0,20.0]','[60.0,20.0,60.0]',20.0,NULL,'finished','[["B","red"],["A","blue"]]',1700000010.5,1700000010.5,1700000140.5,NULL,0);
INSERT INTO "sessions" VALUES('S-19FB1CE14372','P-E56C536E',2,'study','puzzle-1','{"id":"puzzle-1","name":"Puzzle one","kind":"study","size":3,"slots":["A","B","C"],"cubes":[{"name":"red","colour":"#d62728","slot":"C"},{"name":"blue","colour":"#1f77b4","slot":"A"},{"name":"green","colour":"#2ca02c","slot":"B"}],"slot_positions":{"A":[55.0,70.0],"B":[115.0,70.0],"C":[175.0,70.0]},"board":{"width_mm":230.0,"height_mm":140.0}}','C3',0.6,0.2,'[20.0,0.0,20.0]','[60.0,20.0,60.0]',20.0,NULL,'pending','[]',1700000010.5,NULL,NULL,NULL,0);
CREATE TABLE turns (
    session_id TEXT NOT NULL REFERENCES sessions(id),
    k INTEGER NOT NULL,                 -- iteration number, from 1
    human_action TEXT NOT NULL CHECK (human_action IN ('g', 'w', 'b')),
    human_cube TEXT, human_slot TEXT,
    timed_out INTEGER NOT NULL,
    human_duration_s REAL NOT NULL,     -- measured by the server's clock
    client_duration_s REAL,             -- measured by the page, when it sent one
    human_time_s REAL NOT NULL,         -- accounted: t_h of the action
    robot_action TEXT CHECK (robot_action IN ('g', 'w', 'c')),  -- NULL: the human finished
    robot_cube TEXT, robot_slot TEXT, robot_says TEXT,
    robot_time_s REAL NOT NULL,         -- accounted: t_r of the reaction (0 when none)
    robot_shown_after_s REAL NOT NULL,  -- the answer was shown this long after the commit
    iteration_time_s REAL NOT NULL,     -- accounted: human_time_s + robot_time_s (Table 3)
    utilities TEXT,                     -- JSON {g, w, c}: U of each robot action (Eq. 12)
    t_c1 REAL, t_c2 REAL,               -- Eq. 15, for C3
    board_after TEXT NOT NULL,
    placed_after INTEGER NOT NULL,
    wrong_after INTEGER NOT NULL,
    turn_started_at REAL NOT NULL,
    acted_at REAL NOT NULL,
    committed_at REAL NOT NULL,
    PRIMARY KEY (session_id, k)
);
INSERT INTO "turns" VALUES('S-A4E9AF9058B2',1,'b','blue','A',0,3.5,3.25,20.0,'c','blue','A','Take the blue cube off slot A.',60.0,0.0,80.0,'{"g":-1.3333333333333333,"w":0.0,"c":1.3333333333333333}',NULL,NULL,'[]',0,0,1700000000.0,1700000003.5,1700000003.5);
INSERT INTO "turns" VALUES('S-A4E9AF9058B2',2,'g','orange','A',0,3.5,3.25,20.0,'w',NULL,NULL,'I pass my turn.',20.0,0.0,40.0,'{"g":-1.3333333333333333,"w":0.0,"c":-1.3333333333333333}',NULL,NULL,'[["A","orange"]]',1,0,1700000003.5,1700000007.0,1700000007.0);
INSERT INTO "turns" VALUES('S-A4E9AF9058B2',3,'g','blue','B',0,3.5,3.25,20.0,NULL,NULL,NULL,NULL,0.0,0.0,20.0,NULL,NULL,NULL,'[["A","orange"],["B","blue"]]',2,0,1700000007.0,1700000010.5,1700000010.5);
INSERT INTO "turns" VALUES('S-E64816280DD8',1,'w',NULL,NULL,1,20.0,NULL,0.0,'g','red','B','Put the red cube in slot B.',60.0,60.0,60.0,'{"g":1.3333333333333333,"w":0.0,"c":-1.3333333333333333}',54.2857,65.0,'[["B","red"]]',1,0,1700000010.5,1700000040.5,1700000040.5);
INSERT INTO "turns" VALUES('S-E64816280DD8',2,'w',NULL,NULL,1,20.0,NULL,0.0,'g','blue','A','Put the blue cube in slot A.',60.0,60.0,60.0,'{"g":1.3333333333333333,"w":0.0,"c":-1.3333333333333333}',54.2857,65.0,'[["B","red"],["A","blue"]]',2,0,1700000100.5,1700000140.5,1700000140.5);
CREATE INDEX sessions_by_participant ON sessions(participant_id, position);
COMMIT;
