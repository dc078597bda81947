// Requests of one kind (the session, its coverage, its suggestions) answer in the order
// asked: two in flight may come back in either order (a loaded daemon, a field network),
// and the older must not overwrite the newer. ask(kind) starts a request and returns a
// function saying whether it is still the newest of its kind; an event that carries
// newer state than a request in flight supersedes it by asking too.
export class Newest {
  constructor() {
    this.count = new Map();
  }

  ask(kind) {
    const n = (this.count.get(kind) || 0) + 1;
    this.count.set(kind, n);
    return () => this.count.get(kind) === n;
  }
}
